import os

# One BLAS/OpenMP thread per process, set before numpy is first imported (OpenBLAS reads it
# once, at load).  pytest-xdist already runs one worker per core; each worker's OpenBLAS
# would start a thread per core as well and, on small matrices, spin on the core the other
# worker needs: the FE assembly (a batched matmul of 18 x 27 x 81 x 243) took 0.3-0.8 s a
# call that way against 0.03 s with one thread.  Notebook kernels and the CLI subprocesses
# the tests start inherit the setting.  Set a variable to override it.
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import matplotlib  # noqa: E402
import pytest  # noqa: E402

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


#: The suite's longest tests (each several seconds of CPU; `pytest --durations=30`),
#: longest first.  Only the order of the tests changes (a name not found is ignored).
LONG_FIRST = (
    "test_notebooks.py::test_notebook_runs[03_",
    "test_notebooks.py::test_notebook_runs[06_",
    "test_design_catalog.py::test_reach_switch_catalog_design_meets_its_targets",
    "test_notebooks.py::test_notebook_runs[07_",
    "test_notebooks.py::test_notebook_runs[01_",
    "test_tensions.py::test_a_reach_around_finds_the_tension_that_meets_the_targets",
    "test_autocompile.py::test_auto_compiled_switch_gives_the_same_shapes",
    "test_fea.py::test_stiffness_converges_under_refinement",
    "test_fea.py::test_pivot_and_moment_bc_agree_at_small_angle_and_differ_at_large",
    "test_notebooks.py::test_notebook_runs[",
    "test_fea.py::test_moment_is_odd_in_angle",
    "test_checkout.py::test_pytest_collects_from_the_repository_root",
    "test_readers_hypothesis.py::test_cli_fea_sweep_options_hold_the_promise",
    "test_fea.py::test_small_angle_limit_agrees_with_linear_elastic_solve",
    "test_design.py::test_robust_worst_survives_the_catalog_rounding",
)


@pytest.hookimpl(trylast=True)          # after `-m 'not slow'` has deselected
def pytest_collection_modifyitems(config, items):
    """Deal the longest tests out to the xdist workers at the start.

    pytest-xdist's default scheduler first gives each worker a chunk of consecutive tests
    (a quarter of its share), then refills whichever runs low.  A long test collected late
    kept one worker busy after the other had finished; all of them at the front went to the
    first worker in its first chunk.  So each worker's first chunk starts with every
    ``workers``-th of the long tests, longest first, and the short ones fill in around
    them.  Without xdist the order does not matter and is left alone.
    """
    workers = getattr(config, "workerinput", {}).get("workercount")
    if not workers:
        return

    def rank(item):
        return next((i for i, key in enumerate(LONG_FIRST) if key in item.nodeid),
                    len(LONG_FIRST))

    ranks = {id(it): rank(it) for it in items}
    long = sorted((it for it in items if ranks[id(it)] < len(LONG_FIRST)),
                  key=lambda it: ranks[id(it)])
    rest = [it for it in items if ranks[id(it)] == len(LONG_FIRST)]
    chunk = max(len(items) // workers // 4, 2)       # xdist's first chunk per worker
    ordered, pos = [], 0
    for w in range(workers):
        mine = long[w::workers]
        fill = max(chunk - len(mine), 0) if w < workers - 1 else 0
        ordered += mine + rest[pos:pos + fill]
        pos += fill
    items[:] = ordered + rest[pos:]
