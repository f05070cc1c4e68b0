from __future__ import annotations

import pytest

from hrcdsl.control.kinematics import Kinematics
from hrcdsl.control.robot import RobotConfig, load_robot


@pytest.fixture(scope="session")
def iiwa() -> RobotConfig:
    return load_robot("iiwa")


@pytest.fixture(scope="session")
def iiwa_kin(iiwa: RobotConfig) -> Kinematics:
    return Kinematics(iiwa)
