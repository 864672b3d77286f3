import numpy as np
import pinocchio as pin
import pytest

from walking.model import load_robot_model

# How long a subprocess a test starts (a CLI run, an example) may take before it counts as
# hung [s]: a runaway guard only, far above what it takes on a loaded 2-core machine.
RUNAWAY_S = 600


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
