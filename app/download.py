""""Download this run": one zip of the walk on screen (the run's files, `app.export`,
and its replay.html), packed in the app's process and sent to the client who asked."""

from __future__ import annotations

import io
import threading
import zipfile
from typing import TYPE_CHECKING, Any

from view import REPLAY_FILE
from view.meshes import RobotMeshes
from view.replay import ReplaySource, replay_html

if TYPE_CHECKING:
    from app.export import RunExport
    from app.notices import NoticeBoard
    from app.sim_proxy import SimRunner

DOWNLOAD_NOTICE_S = 8.0  # how long "a run is being packed already" stays up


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


class RunDownloads:
    """The download button's work: one zip at a time, built in a thread with meshes of
    its own (RobotMeshes' Pinocchio data is not to be shared with the renderer).

    Args:
        runner: asked for the run's files (the sim process builds them from a copy of
            its walker taken between two ticks).
        notices: where a failure is told.
    """

    def __init__(self, runner: SimRunner, notices: NoticeBoard) -> None:
        self._runner = runner
        self._notices = notices
        self._lock = threading.Lock()
        self._busy = False  # guarded by _lock
        self._meshes: RobotMeshes | None = None
        self.sent = 0  # zips sent

    @property
    def busy(self) -> bool:
        """A zip is being packed."""
        with self._lock:
            return self._busy

    def request(self, client: Any) -> None:
        """Pack the run on screen and send it to `client` (a viser ClientHandle), in a
        thread. A request while a zip is being packed gets a notice instead."""
        if client is None:
            return
        with self._lock:
            busy, self._busy = self._busy, True
        if busy:
            client.add_notification(
                "Download", "A run is being packed already: its zip comes in a few "
                "seconds; click again once it has.", auto_close_seconds=DOWNLOAD_NOTICE_S,
                color="yellow")
            return
        threading.Thread(target=self._send, args=(client,), name="download",
                         daemon=True).start()

    def _send(self, client: Any) -> None:
        packing = client.add_notification("Download", "Packing the run...", loading=True,
                                          with_close_button=False)
        try:
            export = self._runner.export()
            if export.ticks == 0:
                client.add_notification("Download", "Nothing to download yet: press Walk "
                                        "first.", auto_close_seconds=DOWNLOAD_NOTICE_S,
                                        color="yellow")
                return
            if self._meshes is None:
                self._meshes = RobotMeshes()
            data = run_archive(export, self._meshes)
            start, end = export.window_s
            client.send_file_download(f"icub-walk_{start:.2f}-{end:.2f}s.zip", data,
                                      save_immediately=True)
            self.sent += 1
        except Exception as err:  # noqa: BLE001 -- said on the page; the app goes on
            self._notices.post("error", f"download failed: {err!r}")
        finally:
            packing.remove()
            with self._lock:
                self._busy = False
