"""What the app and the CLI both draw, with viser: the scene of one `Snapshot`
(`view.scene`), the robot's meshes (`view.meshes`) and replay.html, a walk's log played
in a browser (`view.replay`).

This layer reads only the method's data (walking's Snapshot and its per-tick log) and
never imports the app or the command lines that stand on top of it.
"""

# The file name of a walk's replay page (the CLI writes it under --out; the app's download
# zips it). Here, not in view.replay, so that naming it loads no viser.
REPLAY_FILE = "replay.html"
