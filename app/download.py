""""Download this run": one zip of the walk on screen, packed in the app's process."""

from __future__ import annotations

import io
import zipfile
from typing import TYPE_CHECKING

from view import REPLAY_FILE
from view.meshes import RobotMeshes
from view.replay import ReplaySource, replay_html

if TYPE_CHECKING:
    from app.export import RunExport


def run_archive(export: RunExport, meshes: RobotMeshes | None = None) -> bytes:
    """One zip of a run's files (`RunExport`: trajectory.csv, joints.csv and
    metrics.json as walking.report writes them) and its REPLAY_FILE."""
    html = replay_html(ReplaySource(export.log, export.footsteps, export.final,
                                    export.steps_done_before), meshes)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, data in export.files.items():
            archive.writestr(name, data)
        # compressed already (zstd, then base64): deflate would gain little, slowly
        archive.writestr(REPLAY_FILE, html, compress_type=zipfile.ZIP_STORED)
    return buffer.getvalue()


