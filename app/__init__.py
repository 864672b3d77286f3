"""The browser teaching app: a viser page showing the walking backend live.

`python -m app` serves it; see `app.server.TeachingApp`. This package never imports
dartpy: the simulation is reached only through `walking.walker.Walker`, from the sim
thread in `app.runner`.
"""
