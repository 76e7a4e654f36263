import pytest

from binpick.cell.gripper import load_gripper
from services.vision.algorithm.pipeline import GripperPoseEstimator
from services.vision.synthetic import default_cell


@pytest.fixture(scope="session")
def cell_and_walls():
    return default_cell()


@pytest.fixture(scope="session")
def gripper():
    return load_gripper("parallel_jaw")


@pytest.fixture(scope="session")
def estimator(cell_and_walls, gripper):
    return GripperPoseEstimator(cell_and_walls[0], gripper)


