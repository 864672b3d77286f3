"""The browser teaching app: a viser page showing the walking backend live.

`python -m app` serves it; see `app.server.TeachingApp`. The server process never
imports dartpy or the compiled kernels: the simulation (`walking.walker.Walker`) runs in
a child process, started by `app.runner`.
"""
