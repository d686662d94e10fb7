import pytest

from scenarios.wagon import WagonParameters


@pytest.fixture
def wagon():
    return WagonParameters()


@pytest.fixture
def empty_wagon():
    return WagonParameters(load="empty")
