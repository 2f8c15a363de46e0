import signal

import numpy as np
import pytest


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", default=False, help="run the long studies marked slow")


#: per-test limit [s] of a long study (``--runslow``); the default tests have pyproject's ``timeout``
SLOW_TIMEOUT_S = 2400


def pytest_collection_modifyitems(config, items):
    if config.getoption("--runslow"):
        for item in items:  # a long study gets a longer limit, never none (pytest-timeout)
            if "slow" in item.keywords and item.get_closest_marker("timeout") is None:
                item.add_marker(pytest.mark.timeout(SLOW_TIMEOUT_S))
        return
    skip = pytest.mark.skip(reason="long study: run with --runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def sigint_raises():
    """Ctrl-C raises KeyboardInterrupt in this process during the test, also when the suite was started with
    SIGINT ignored (under nohup, or from a script in the background, where it is inherited as ignored)."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def cantilever(n_elem=20, L=1.0, EA=1e7, EI=1.0, kGA=None, arm=None, angle=0.0):
    """A straight cantilever clamped at node 0, as a corot.FrameModel."""
    from corot import FrameModel

    t = np.linspace(0.0, L, n_elem + 1)
    X = np.column_stack([t * np.cos(angle), t * np.sin(angle)])
    conn = np.column_stack([np.arange(n_elem), np.arange(1, n_elem + 1)])
    fixed = np.zeros(3 * (n_elem + 1), dtype=bool)
    fixed[:3] = True
    return FrameModel(X=X, conn=conn, EA=EA, EI=EI, kGA=kGA, arm=arm, cut=None, fixed=fixed)
