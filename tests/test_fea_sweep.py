"""fea.sweep: parallel necks, one transaction per folder, incomplete folders refused."""
import json
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from modten_design.errors import ConvergenceError, DataError, ParameterError
from modten_design.fea import MeshSpec, solve_bending, sweep
from modten_design.fea import solve as fea_solve
from modten_design.joint import reference_joint
from modten_design.stiffness import fit_joint_stiffness, read_fea, write_fea_table
from modten_design.stiffness.manifest import MARKER

TINY = MeshSpec(n_square=2, n_ring=1, n_axial=4)
OPTS = dict(quality=TINY, max_angle_deg=4.0, step_deg=2.0)


def _tables(folder):
    """Every table's bytes, without the command line (which names the folder)."""
    return {p.name: "".join(l for l in p.read_text().splitlines(True)
                            if not l.startswith("# command:"))
            for p in sorted(folder.glob("neck_*.csv"))}


def test_jobs_1_and_2_and_an_executor_write_the_same_tables(tmp_path):
    # two necks are enough to share out: each mode solves both, in parallel where it can
    necks = [4.0, 6.0]
    one = sweep(necks, tmp_path / "one", jobs=1, **OPTS)
    two = sweep(necks, tmp_path / "two", jobs=2, **OPTS)
    with ThreadPoolExecutor(2) as pool:
        ex = sweep(necks, tmp_path / "ex", executor=pool, **OPTS)
    assert one.success and two.success and ex.success
    assert _tables(tmp_path / "one") == _tables(tmp_path / "two") == _tables(tmp_path / "ex")
    assert len(_tables(tmp_path / "one")) == 2
    # the tables are the direct solves, in neck order
    direct = solve_bending(reference_joint(6.0), quality=TINY, angles=np.radians([0, 2, 4]))
    assert np.allclose(read_fea(tmp_path / "two").curves[1].moment, direct.moment, rtol=1e-9)
    assert [r["neck_mm"] for r in two.necks] == [4.0, 6.0]
    # the manifest lists every table with its size and hash, and nothing is left over
    manifest = json.loads((tmp_path / "two" / "sweep.json").read_text())
    assert [t["file"] for t in manifest["tables"]] == sorted(_tables(tmp_path / "two"))
    assert all(len(t["sha256"]) == 64 and t["bytes"] > 0 for t in manifest["tables"])
    assert not (tmp_path / "two" / MARKER).exists()


def test_progress_counts_every_step_and_every_neck(tmp_path):
    seen = []
    sweep([4.0, 5.0], tmp_path / "a", progress=lambda n, i, total: seen.append((n, i, total)),
          **OPTS)
    assert seen == [(4.0, 1, 2), (4.0, 2, 2), (5.0, 1, 2), (5.0, 2, 2)]
    seen.clear()
    with ThreadPoolExecutor(2) as pool:
        sweep([4.0, 5.0], tmp_path / "b", executor=pool,
              progress=lambda n, i, total: seen.append((n, i, total)), **OPTS)
    assert sorted(seen) == [(4.0, 2, 2), (5.0, 2, 2)]


def test_a_failing_neck_names_itself_and_writes_nothing(tmp_path, monkeypatch):
    real = fea_solve.solve_bending

    def failing(joint, *args, **kwargs):
        if abs(joint.neck_diameter - 5e-3) < 1e-9:
            kwargs.update(max_iterations=1, max_cuts=0)
        return real(joint, *args, **kwargs)

    out = tmp_path / "s"
    sweep([4.0, 5.0], out, **OPTS)
    before = _tables(out), (out / "sweep.json").read_text()
    monkeypatch.setattr(fea_solve, "solve_bending", failing)
    with pytest.raises(ConvergenceError, match=r"^neck 5 mm: .*bend angle 2 deg"):
        sweep([4.0, 5.0], tmp_path / "new", **OPTS)
    assert not (tmp_path / "new").exists()
    # an earlier complete sweep in the folder is left exactly as it was
    with pytest.raises(ConvergenceError, match="neck 5 mm"):
        sweep([4.0, 5.0], out, force=True, **{**OPTS, "max_angle_deg": 6.0})
    assert (_tables(out), (out / "sweep.json").read_text()) == before
    assert not (out / MARKER).exists()
    assert len(read_fea(out)) == 2


def test_bad_requests_are_refused_before_any_work(tmp_path):
    with pytest.raises(ParameterError, match="given twice"):
        sweep([4.0, 4.0], tmp_path / "x", **OPTS)
    with pytest.raises(ParameterError, match="given twice"):
        sweep("4,4", tmp_path / "x", **OPTS)
    with pytest.raises(ParameterError, match="jobs"):
        sweep([4.0], tmp_path / "x", jobs=0, **OPTS)
    with pytest.raises(ParameterError, match="centre"):
        sweep([4.0], tmp_path / "x", bc="moment", centre_mm=(0, 0), **OPTS)
    with pytest.raises(ParameterError, match="bc"):
        sweep([4.0], tmp_path / "x", bc="clamped", **OPTS)
    assert not (tmp_path / "x").exists()
    # a table of another sweep in the folder could not be listed in its sweep.json
    write_fea_table(tmp_path / "y" / "neck_9.0mm.csv", 9.0, [0, 3], [0, 1])
    with pytest.raises(ParameterError, match="neck_9.0mm.csv"):
        sweep([4.0], tmp_path / "y", **OPTS)
    sweep([4.0], tmp_path / "z", **OPTS)
    with pytest.raises(FileExistsError):
        sweep([4.0], tmp_path / "z", **OPTS)


def test_cli_refuses_a_repeated_neck(tmp_path, capsys):
    from modten_design.cli import main
    assert main(["fea", "sweep", "--necks", "4,4", "--quality", "coarse", "--no-progress",
                 "-o", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "given twice" in err[0]
    assert not (tmp_path / "x").exists()


def test_incomplete_sweep_folders_are_refused(tmp_path):
    out = tmp_path / "s"
    sweep([4.0, 5.0], out, **OPTS)
    assert len(fit_joint_stiffness(out)) == 2
    # a sweep running (or killed) in the folder
    (out / MARKER).write_text("modten fea sweep ...\n")
    with pytest.raises(DataError, match="incomplete"):
        read_fea(out)
    (out / MARKER).unlink()
    # a table changed after the sweep
    t = out / "neck_5.0mm.csv"
    good = t.read_text()
    t.write_text(good.replace("neck_mm,angle_deg", "neck_mm,angle_deg", 1) + "5,6,1\n")
    with pytest.raises(DataError, match="incomplete.*neck_5.0mm.csv"):
        fit_joint_stiffness(out)
    t.write_text(good)
    # a table missing, or one added
    (out / "neck_4.0mm.csv").rename(tmp_path / "moved.csv")
    with pytest.raises(DataError, match="neck_4.0mm.csv.*missing"):
        read_fea(out)
    (tmp_path / "moved.csv").rename(out / "neck_4.0mm.csv")
    write_fea_table(out / "neck_6.0mm.csv", 6.0, [0, 3], [0, 1])
    with pytest.raises(DataError, match="neck_6.0mm.csv.*not in sweep.json"):
        read_fea(out)
    (out / "neck_6.0mm.csv").unlink()
    # a broken manifest
    (out / "sweep.json").write_text("{")
    with pytest.raises(DataError, match="incomplete"):
        read_fea(out)
    # the tables one by one are still readable
    assert len(read_fea(out / "neck_4.0mm.csv", out / "neck_5.0mm.csv")) == 2


def test_hand_made_folders_without_a_manifest_are_read(tmp_path):
    for neck in (3.0, 4.0):
        write_fea_table(tmp_path / f"neck_{neck}mm.csv", neck, [0, 3, 6], [0, neck, 2 * neck])
    assert len(fit_joint_stiffness(tmp_path)) == 2


def test_bundled_sets_are_complete_sweeps():
    from modten_design.resources import bundled_path
    root = bundled_path("fea_data")
    for folder in [root] + sorted(p for p in root.iterdir() if p.is_dir()
                                  and (p / "sweep.json").exists()):
        assert len(read_fea(folder)) >= 2, folder
