"""4×4 matrix algebra in plain floats, unrolled (numpy's per-call overhead dominates here).

A square matrix is a flat list of 16 floats in row-major order.  The inverse Cholesky
factor M = L⁻¹ of a symmetric positive definite A = L Lᵀ is kept as its 10 lower entries
``(m00, m10, m11, m20, m21, m22, m30, m31, m32, m33)``; then A⁻¹ = Mᵀ M.
"""

import math


def inverse_cholesky(a):
    """M = L⁻¹ for A = L Lᵀ (``a`` flat, symmetric positive definite).

    Raises
    ------
    FloatingPointError
        If ``a`` is not numerically positive definite.
    """
    a00, a10, a11, a20, a21, a22, a30, a31, a32, a33 = (
        a[0], a[4], a[5], a[8], a[9], a[10], a[12], a[13], a[14], a[15])
    if not a00 > 0.0:
        raise FloatingPointError("matrix is not positive definite")
    l00 = math.sqrt(a00)
    l10, l20, l30 = a10 / l00, a20 / l00, a30 / l00
    d1 = a11 - l10 * l10
    if not d1 > 0.0:
        raise FloatingPointError("matrix is not positive definite")
    l11 = math.sqrt(d1)
    l21, l31 = (a21 - l20 * l10) / l11, (a31 - l30 * l10) / l11
    d2 = a22 - l20 * l20 - l21 * l21
    if not d2 > 0.0:
        raise FloatingPointError("matrix is not positive definite")
    l22 = math.sqrt(d2)
    l32 = (a32 - l30 * l20 - l31 * l21) / l22
    d3 = a33 - l30 * l30 - l31 * l31 - l32 * l32
    if not d3 > 0.0:
        raise FloatingPointError("matrix is not positive definite")
    l33 = math.sqrt(d3)
    m00, m11, m22, m33 = 1.0 / l00, 1.0 / l11, 1.0 / l22, 1.0 / l33
    m10 = -l10 * m00 * m11
    m21 = -l21 * m11 * m22
    m20 = -(l20 * m00 + l21 * m10) * m22
    m32 = -l32 * m22 * m33
    m31 = -(l31 * m11 + l32 * m21) * m33
    m30 = -(l30 * m00 + l31 * m10 + l32 * m20) * m33
    return (m00, m10, m11, m20, m21, m22, m30, m31, m32, m33)


def column_norms_squared(m):
    """‖M eⱼ‖² for j = 0..3."""
    m00, m10, m11, m20, m21, m22, m30, m31, m32, m33 = m
    return (m00 * m00 + m10 * m10 + m20 * m20 + m30 * m30,
            m11 * m11 + m21 * m21 + m31 * m31,
            m22 * m22 + m32 * m32,
            m33 * m33)


def whitened_products(m, w, r):
    """With Y = M W (``w`` flat symmetric): (Yᵀ M r, Yᵀ Y flat), i.e. (W A⁻¹ r, W A⁻¹ W)."""
    m00, m10, m11, m20, m21, m22, m30, m31, m32, m33 = m
    (w00, w01, w02, w03, w10, w11, w12, w13, w20, w21, w22, w23, w30, w31, w32, w33) = w
    r0, r1, r2, r3 = r
    y00 = m00 * w00
    y01 = m00 * w01
    y02 = m00 * w02
    y03 = m00 * w03
    y10 = m10 * w00 + m11 * w10
    y11 = m10 * w01 + m11 * w11
    y12 = m10 * w02 + m11 * w12
    y13 = m10 * w03 + m11 * w13
    y20 = m20 * w00 + m21 * w10 + m22 * w20
    y21 = m20 * w01 + m21 * w11 + m22 * w21
    y22 = m20 * w02 + m21 * w12 + m22 * w22
    y23 = m20 * w03 + m21 * w13 + m22 * w23
    y30 = m30 * w00 + m31 * w10 + m32 * w20 + m33 * w30
    y31 = m30 * w01 + m31 * w11 + m32 * w21 + m33 * w31
    y32 = m30 * w02 + m31 * w12 + m32 * w22 + m33 * w32
    y33 = m30 * w03 + m31 * w13 + m32 * w23 + m33 * w33
    v0 = m00 * r0
    v1 = m10 * r0 + m11 * r1
    v2 = m20 * r0 + m21 * r1 + m22 * r2
    v3 = m30 * r0 + m31 * r1 + m32 * r2 + m33 * r3
    gain_r = (y00 * v0 + y10 * v1 + y20 * v2 + y30 * v3,
              y01 * v0 + y11 * v1 + y21 * v2 + y31 * v3,
              y02 * v0 + y12 * v1 + y22 * v2 + y32 * v3,
              y03 * v0 + y13 * v1 + y23 * v2 + y33 * v3)
    g00 = y00 * y00 + y10 * y10 + y20 * y20 + y30 * y30
    g01 = y00 * y01 + y10 * y11 + y20 * y21 + y30 * y31
    g02 = y00 * y02 + y10 * y12 + y20 * y22 + y30 * y32
    g03 = y00 * y03 + y10 * y13 + y20 * y23 + y30 * y33
    g11 = y01 * y01 + y11 * y11 + y21 * y21 + y31 * y31
    g12 = y01 * y02 + y11 * y12 + y21 * y22 + y31 * y32
    g13 = y01 * y03 + y11 * y13 + y21 * y23 + y31 * y33
    g22 = y02 * y02 + y12 * y12 + y22 * y22 + y32 * y32
    g23 = y02 * y03 + y12 * y13 + y22 * y23 + y32 * y33
    g33 = y03 * y03 + y13 * y13 + y23 * y23 + y33 * y33
    return gain_r, [g00, g01, g02, g03,
                    g01, g11, g12, g13,
                    g02, g12, g22, g23,
                    g03, g13, g23, g33]


def congruence(phi, p):
    """Φ P Φᵀ for a 4×4 Φ and a symmetric P (both flat), symmetric by construction."""
    (f00, f01, f02, f03, f10, f11, f12, f13, f20, f21, f22, f23, f30, f31, f32, f33) = phi
    (p00, p01, p02, p03, p10, p11, p12, p13, p20, p21, p22, p23, p30, p31, p32, p33) = p
    a00 = f00 * p00 + f01 * p10 + f02 * p20 + f03 * p30
    a01 = f00 * p01 + f01 * p11 + f02 * p21 + f03 * p31
    a02 = f00 * p02 + f01 * p12 + f02 * p22 + f03 * p32
    a03 = f00 * p03 + f01 * p13 + f02 * p23 + f03 * p33
    a10 = f10 * p00 + f11 * p10 + f12 * p20 + f13 * p30
    a11 = f10 * p01 + f11 * p11 + f12 * p21 + f13 * p31
    a12 = f10 * p02 + f11 * p12 + f12 * p22 + f13 * p32
    a13 = f10 * p03 + f11 * p13 + f12 * p23 + f13 * p33
    a20 = f20 * p00 + f21 * p10 + f22 * p20 + f23 * p30
    a21 = f20 * p01 + f21 * p11 + f22 * p21 + f23 * p31
    a22 = f20 * p02 + f21 * p12 + f22 * p22 + f23 * p32
    a23 = f20 * p03 + f21 * p13 + f22 * p23 + f23 * p33
    a30 = f30 * p00 + f31 * p10 + f32 * p20 + f33 * p30
    a31 = f30 * p01 + f31 * p11 + f32 * p21 + f33 * p31
    a32 = f30 * p02 + f31 * p12 + f32 * p22 + f33 * p32
    a33 = f30 * p03 + f31 * p13 + f32 * p23 + f33 * p33
    o00 = a00 * f00 + a01 * f01 + a02 * f02 + a03 * f03
    o01 = a00 * f10 + a01 * f11 + a02 * f12 + a03 * f13
    o02 = a00 * f20 + a01 * f21 + a02 * f22 + a03 * f23
    o03 = a00 * f30 + a01 * f31 + a02 * f32 + a03 * f33
    o11 = a10 * f10 + a11 * f11 + a12 * f12 + a13 * f13
    o12 = a10 * f20 + a11 * f21 + a12 * f22 + a13 * f23
    o13 = a10 * f30 + a11 * f31 + a12 * f32 + a13 * f33
    o22 = a20 * f20 + a21 * f21 + a22 * f22 + a23 * f23
    o23 = a20 * f30 + a21 * f31 + a22 * f32 + a23 * f33
    o33 = a30 * f30 + a31 * f31 + a32 * f32 + a33 * f33
    return [o00, o01, o02, o03,
            o01, o11, o12, o13,
            o02, o12, o22, o23,
            o03, o13, o23, o33]
