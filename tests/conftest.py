import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from walking.model import load_robot_model

# How long a subprocess a test starts (a CLI run, an example) may take before it counts as
# hung [s]: a runaway guard only, far above what it takes on a loaded 2-core machine.
RUNAWAY_S = 600

# A short walk that calls every compiled kernel with the signatures the suite uses (double
# and single support, the feasibility check, a push that the DCM step adjustment answers):
# run once before the workers start, it fills numba's on-disk cache, which every worker and
# every subprocess then loads (about 1 s) instead of compiling the same kernels side by
# side (about 25 s of CPU each in a fresh clone, and the workers start together).
KERNEL_WARMUP_WALK = [
    "--preset", "fast", "--max-time", "1.0", "--step-adjustment", "dcm",
    "--push", "0.8:3:90", "--no-plots", "--no-replay",
]  # fmt: skip


def pytest_configure(config):
    """In the xdist controller, before it starts workers: compile the kernels once."""
    is_worker = hasattr(config, "workerinput")
    workers = config.getoption("numprocesses", default=None) or 0
    if is_worker or workers == 0 or config.getoption("collectonly"):
        return
    import tempfile

    from cli.walk import EXIT_CODES

    with tempfile.TemporaryDirectory() as out:
        run = subprocess.run(
            [sys.executable, "-m", "walking", *KERNEL_WARMUP_WALK, "--out", out],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, timeout=RUNAWAY_S,
        )  # fmt: skip
    # It ends by its --max-time (exit code 5). Anything else is for the tests to find (they
    # compile what is missing themselves); the warning says the warm-up did not do its job.
    if run.returncode != EXIT_CODES["stopped"]:
        config.issue_config_time_warning(
            pytest.PytestWarning(f"kernel warm-up walk exited {run.returncode}: {run.stderr}"),
            stacklevel=2,
        )


@pytest.fixture(scope="session")
def robot():
    return load_robot_model()


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


def random_state(robot, rng):
    """A random configuration (limited joint range) and velocity."""
    q = pin.neutral(robot.model)
    q[:3] = rng.uniform(-1, 1, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[7:] = rng.uniform(-0.8, 0.8, robot.na)
    v = rng.normal(size=robot.nv)
    return q, v


@pytest.fixture(scope="module")
def app():
    """The real app on a free port, headless, for one test module."""
    from unittest import mock

    from app.server import TeachingApp
    from tests.app_helpers import RUNAWAY_S, free_port

    # Hermetic: viser must not try to build its web client (node, network).
    with mock.patch("viser._client_autobuild.ensure_client_is_built"):
        the_app = TeachingApp(port=free_port())
    the_app.start(timeout_s=RUNAWAY_S)  # a loaded machine may take long to build the walker
    yield the_app
    the_app.stop()
