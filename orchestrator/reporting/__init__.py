"""Recording a run (observers), its metrics, plots and the scenario summary."""
