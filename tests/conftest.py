import os

import matplotlib
import pytest

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")
# No background builds of compiled="auto" in the suite (set the variable to test with
# them): a build's gcc takes a core from the test workers (about 15 % of the suite's time
# on 2 cores), and a test's numbers then do not depend on when a build finished.  The
# switch itself is tested with explicit thresholds (test_autocompile.py), the compiled and
# native paths with compiled=True.
os.environ.setdefault("MODTEN_AUTO_COMPILE_AFTER", "0")


@pytest.fixture
def rng():
    import numpy as np
    return np.random.default_rng(20261215)
