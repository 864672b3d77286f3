"""The side panel's tabs and panels, one module each. A panel builds its widgets inside
the tab it is given and then only reads the published state (`RunnerState`, its
`Snapshot`): it never touches the simulation and never recomputes physics.

- `plots`: live uPlot charts of the last seconds (CoM, swing foot, forces, ZMP, QP).
- `qp`: the QP's inner state (status, iterations, tasks' residuals, active constraints).
- `plan`: the feasibility verdict of the gait on the sliders and both swing rules.
- `explain`: short notes for a class, per layer of the scene and per panel.
"""
