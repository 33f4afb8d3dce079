import pytest


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", default=False, help="run the long physics runs in full")


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: long physics runs (shortened unless --runslow)")


@pytest.fixture(scope="session")
def runslow(request) -> bool:
    """True with --runslow: long physics tests use their full settings."""
    return request.config.getoption("--runslow")
