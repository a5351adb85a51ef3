"""Search resume state is an input like any other: damaged, fake or foreign chunks are recomputed."""
import json
import pickle
import shutil

import numpy as np
import pytest

from tether_capture import cli
from tether_capture.analysis import search as S
from tether_capture.core import InputError

GRID = ["--planet", "venus", "--theta-step-deg", "120", "--rate-step-deg-s", "0.2", "--rate-max-deg-s", "0.2",
        "--workers", "1", "--no-progress", "--json"]


def _search(capsys, out, extra=()):
    code = cli.main(["search", *GRID, "--out", str(out), *extra])
    cap = capsys.readouterr()
    return code, cap


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "s"
    grid = S.make_grid("venus", 100.0, 120.0, 0.2, 0.2)
    tables = S.run_search(grid, out, workers=1)
    return out, tables["venus"]


def _same(tables, ref):
    for k in S.FIELDS:
        np.testing.assert_array_equal(tables[k], ref[k])


def _rerun(out):
    grid = S.make_grid("venus", 100.0, 120.0, 0.2, 0.2)
    return S.run_search(grid, out, workers=1)["venus"]


@pytest.mark.parametrize("damage", ["garbage", "nan", "wrong_shape", "no_hash", "bad_manifest", "manifest_list",
                                    "other_grid_without_manifest"])
def test_damaged_resume_state_is_recomputed(tmp_path, reference, damage):
    src, ref = reference
    out = tmp_path / "s"
    shutil.copytree(src, out)
    chunk = out / "chunks" / "venus_0001.npz"
    spec = next(s for s in S.make_grid("venus", 100.0, 120.0, 0.2, 0.2).chunks() if s["key"] == "venus_0001")
    if damage == "garbage":
        chunk.write_bytes(b"PK\x03\x04 not a zip at all")
    elif damage == "nan":
        arrays = {k: np.full(3, np.nan) for k in S.FIELDS}
        np.savez(chunk, spec_hash=np.array(S.spec_hash(spec)), **arrays)
    elif damage == "wrong_shape":
        np.savez(chunk, spec_hash=np.array(S.spec_hash(spec)), **{k: np.zeros(7) for k in S.FIELDS})
    elif damage == "no_hash":       # a fake chunk: plausible numbers, nothing to say what they are
        np.savez(chunk, **{k: np.ones(3) for k in S.FIELDS})
    elif damage == "bad_manifest":
        (out / "manifest.json").write_text("{ not json")
    elif damage == "manifest_list":
        (out / "manifest.json").write_text("[1, 2]")
    else:
        # a chunk of another grid (rate 0.3 deg/s) under this grid's name, the manifest deleted
        (out / "manifest.json").unlink()
        other = dict(spec, rate_deg_s=0.3)
        arrays = S.evaluate_chunk(other)["arrays"]
        np.savez(chunk, spec_hash=np.array(S.spec_hash(other)), **arrays)
    _same(_rerun(out), ref)


def test_a_file_in_the_way_is_one_line(tmp_path, capsys):
    out = tmp_path / "s"
    out.mkdir()
    (out / "chunks").write_text("in the way")
    code, cap = _search(capsys, out)
    assert code == 2 and len(cap.err.strip().splitlines()) == 1 and "chunks" in cap.err
    assert json.loads(cap.out)["exit_status"] == 2
    shutil.rmtree(out)
    out.mkdir()
    (out / "chunks").mkdir()
    (out / "chunks" / "venus_0000.npz").mkdir()    # a directory where a chunk goes
    code, cap = _search(capsys, out)
    assert code == 2 and len(cap.err.strip().splitlines()) == 1 and "in the way" in cap.err


def test_temporary_names_are_unique(tmp_path, reference):
    """Two searches on one --out: each writes its own temporary file, the last rename wins whole."""
    spec = next(S.make_grid("venus", 100.0, 120.0, 0.2, 0.2).chunks())
    (tmp_path / "c").mkdir()
    names = set()
    orig = S.os.replace

    def spy(a, b):
        names.add(str(a))
        return orig(a, b)
    S.os.replace = spy
    try:
        for _ in range(3):
            S._save_chunk(tmp_path / "c", spec, {k: np.zeros(3) for k in S.FIELDS})
    finally:
        S.os.replace = orig
    assert len(names) == 3
    assert [p.name for p in (tmp_path / "c").iterdir()] == ["venus_0000.npz"]


def test_the_input_error_crosses_the_process_boundary():
    e = pickle.loads(pickle.dumps(InputError("theta0_deg", "x" * 10_000, "[-360, 360]")))
    assert isinstance(e, InputError) and e.parameter == "theta0_deg" and len(str(e)) < 200
    from concurrent.futures import ProcessPoolExecutor
    with ProcessPoolExecutor(max_workers=1) as pool:
        fut = pool.submit(S.evaluate_chunk, {"key": "x", "planet": "pluto", "length_m": 1e5, "rate_deg_s": 0.1,
                                             "thetas_deg": [0.0], "integrator": "compiled"})
        with pytest.raises(InputError) as info:
            fut.result()
    assert info.value.parameter == "planet"


def test_an_interrupted_optimisation_does_not_overwrite_a_finished_result(tmp_path, capsys, monkeypatch):
    import os
    import signal
    from suite_helpers import ROOT
    from tether_capture.analysis import control as C

    case = str(ROOT / "config" / "control" / "table4_case1.yaml")
    good = tmp_path / "table4_case1_result.json"
    good.write_text('{"finished": true}\n')
    real = C.optimize

    def interrupted(case, progress=None, interrupt=None):
        os.kill(os.getpid(), signal.SIGTERM)      # the signal arrives while the optimiser runs
        return real(case, progress=progress, interrupt=interrupt)
    monkeypatch.setattr(C, "optimize", interrupted)
    code = cli.main(["optimize-control", case, "--optimizer", "polish", "--max-evaluations", "20", "--out",
                     str(tmp_path), "--no-progress", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 128 + signal.SIGTERM and out["interrupted"] is True
    assert good.read_text() == '{"finished": true}\n'
    assert (tmp_path / "table4_case1_interrupted_result.json").is_file()
