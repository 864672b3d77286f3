"""The stability map: a grid of walks (`sweep.grid`) run in worker processes or on dask
(`sweep.run`), its table and sweep.csv (`sweep.table`), its picture
(`sweep.stability_map`) and its command line, `python -m walking.sweep`
(`sweep.command`). The app's map panel reads sweeps with `sweep.table` and draws them
with `sweep.stability_map`, neither of which loads the simulator.
"""
