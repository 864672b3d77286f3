"""The browser teaching app: a viser page showing the walking backend live.

`python -m app` serves it (`app.server.TeachingApp`). The server process never imports
dartpy or the compiled kernels: the simulation (`walking.walker.Walker`) runs in a child
process (`app.sim_process`), behind its proxy (`app.sim_proxy.SimRunner`); the two speak
in `app.protocol`'s commands and states.
"""
