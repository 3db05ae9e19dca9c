"""Independent implementations of the four FMUs' cores, written from MODEL.md alone.

They produce the cross-check references ``<Model>_ref.csv`` (``python -m
tests.conformance.reference``) and import nothing of the project: the arm's equations of
motion come from Gauss-Legendre quadrature of the kinematics' Jacobians and convective
accelerations (not the closed-form M and h of the plant), the filter's Jacobian from
complex-step differentiation of its RK4 map, the fuzzy systems' centroids from adaptive
quadrature of the aggregated output set, the LQR gain from the Hamiltonian's stable
eigenvectors.  Where MODEL.md leaves a choice to the implementation, the FMU READMEs
document it and these follow them.
"""
