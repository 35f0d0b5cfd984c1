"""The disk cache of per-condition computations (cuetune.diskcache): the same bits back, a new
entry for new inputs or code, whole files under concurrent writers, no harm when it fails."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

from cuetune import diskcache


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    folder = tmp_path / "cache"
    monkeypatch.setenv(diskcache.ENV, str(folder))
    return folder


def _awkward_arrays() -> dict[str, np.ndarray]:
    """Values whose bits a lossy store would change: -0, nan, inf, subnormals, 1 ulp."""
    rng = np.random.default_rng(7)
    return {"x": rng.standard_normal((4, 5)),
            "odd": np.array([-0.0, np.nan, np.inf, -np.inf, 5e-324, 1.0 + 2.0**-52]),
            "scalar": np.array(3.25)}


def _counting(arrays: dict[str, np.ndarray]):
    calls = []

    def compute() -> dict[str, np.ndarray]:
        calls.append(1)
        return {k: v.copy() for k, v in arrays.items()}

    return compute, calls


def _source(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "mod.py"
    p.write_text(text)
    diskcache._fingerprints.clear()  # a source edited within the process
    return p


def test_second_call_reads_the_same_bits_without_computing(cache: Path, tmp_path: Path) -> None:
    want = _awkward_arrays()
    compute, calls = _counting(want)
    src = _source(tmp_path, "x = 1\n")
    first = diskcache.cached_arrays("thing", {"a": 0.1, "b": [1, 2]}, [src], compute)
    second = diskcache.cached_arrays("thing", {"b": [1, 2], "a": 0.1}, [src], compute)
    assert len(calls) == 1
    assert len(list((cache / "thing").glob("*.npz"))) == 1
    for got in (first, second):
        assert set(got) == set(want)
        for k, v in want.items():
            assert got[k].dtype == v.dtype and got[k].shape == v.shape
            assert got[k].tobytes() == v.tobytes(), k


def test_other_inputs_or_code_make_a_new_entry(cache: Path, tmp_path: Path) -> None:
    compute, calls = _counting(_awkward_arrays())
    src = _source(tmp_path, "x = 1\n")
    diskcache.cached_arrays("thing", {"a": 0.1}, [src], compute)
    diskcache.cached_arrays("thing", {"a": 0.1 + 2**-55}, [src], compute)  # 1 ulp away
    assert len(calls) == 2
    src = _source(tmp_path, "x = 2\n")
    diskcache.cached_arrays("thing", {"a": 0.1}, [src], compute)
    assert len(calls) == 3
    assert len(list((cache / "thing").glob("*.npz"))) == 3


def test_a_damaged_or_foreign_entry_is_recomputed_and_replaced(cache: Path,
                                                               tmp_path: Path) -> None:
    want = _awkward_arrays()
    compute, calls = _counting(want)
    src = _source(tmp_path, "x = 1\n")
    diskcache.cached_arrays("thing", {"a": 1}, [src], compute)
    (entry,) = (cache / "thing").glob("*.npz")
    entry.write_bytes(entry.read_bytes()[:100])  # cut short
    got = diskcache.cached_arrays("thing", {"a": 1}, [src], compute)
    assert len(calls) == 2 and got["x"].tobytes() == want["x"].tobytes()
    # another entry's file under this name (as a hash collision would put it): its tag differs
    diskcache.cached_arrays("thing", {"a": 2}, [src], compute)
    other = next(p for p in (cache / "thing").glob("*.npz") if p != entry)
    entry.write_bytes(other.read_bytes())
    diskcache.cached_arrays("thing", {"a": 1}, [src], compute)
    assert len(calls) == 4
    diskcache.cached_arrays("thing", {"a": 1}, [src], compute)
    assert len(calls) == 4  # replaced by a whole, right entry


def test_off_and_an_unwritable_folder_compute_as_without_a_cache(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        caplog: pytest.LogCaptureFixture) -> None:
    want = _awkward_arrays()
    compute, calls = _counting(want)
    src = _source(tmp_path, "x = 1\n")
    monkeypatch.setenv(diskcache.ENV, "off")
    assert diskcache.cache_dir() is None
    for _ in range(2):
        assert diskcache.cached_arrays("thing", {}, [src], compute)["x"].tobytes() == \
            want["x"].tobytes()
    assert len(calls) == 2
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(diskcache.ENV, str(blocker / "cache"))
    with caplog.at_level("WARNING", logger="cuetune.diskcache"):
        got = diskcache.cached_arrays("thing", {}, [src], compute)
    assert got["odd"].tobytes() == want["odd"].tobytes() and len(calls) == 3
    assert "cannot write" in caplog.text and diskcache.ENV in caplog.text


def test_default_folder_follows_xdg(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv(diskcache.ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert diskcache.cache_dir() == tmp_path / "cuetune"


def test_concurrent_writers_leave_one_whole_entry(cache: Path, tmp_path: Path) -> None:
    big = {"x": np.arange(200_000, dtype=float) * np.pi}
    src = _source(tmp_path, "x = 1\n")
    barrier = threading.Barrier(6)
    results: list[dict[str, np.ndarray]] = []

    def compute() -> dict[str, np.ndarray]:
        barrier.wait()  # every thread misses, then all write at once
        return {"x": big["x"].copy()}

    def run() -> None:
        results.append(diskcache.cached_arrays("race", {"n": 1}, [src], compute))

    threads = [threading.Thread(target=run) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 6 and all(r["x"].tobytes() == big["x"].tobytes() for r in results)
    files = list((cache / "race").iterdir())
    assert len(files) == 1 and files[0].suffix == ".npz"  # no temporary file left
    again = diskcache.cached_arrays("race", {"n": 1}, [src], lambda: {"x": np.zeros(1)})
    assert again["x"].tobytes() == big["x"].tobytes()


def test_turbulence_spectra_from_the_cache_equal_the_integration(cache: Path) -> None:
    from cuetune.scenarios import turbulence as tu

    kappa = tuple(np.logspace(-2.0, 1.0, 4))
    direct = tu._integrate_spectra(0.3, kappa)
    tu._dimensionless_spectra.cache_clear()
    tu._dimensionless_spectra(0.3, kappa)  # integrated and stored
    tu._dimensionless_spectra.cache_clear()
    stored = tu._dimensionless_spectra(0.3, kappa)  # read back
    tu._dimensionless_spectra.cache_clear()
    assert list((cache / "dimensionless_spectra").glob("*.npz"))
    assert set(stored) == set(direct)
    for k in direct:
        assert stored[k].tobytes() == direct[k].tobytes(), k


def test_rate_derivatives_from_the_cache_equal_the_identified(
        cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from cuetune.scenarios import identify
    from cuetune.scenarios.rotational import RateDerivatives

    rng = np.random.default_rng(3)
    made = RateDerivatives(moment=rng.standard_normal((3, 3)), gust=rng.standard_normal((3, 3)),
                           flapping=rng.standard_normal((2, 3)),
                           flapping_gust=rng.standard_normal((2, 3)), wind_kt=33.0)
    calls = []
    monkeypatch.setattr(identify, "identify_rate_derivatives",
                        lambda w, r: calls.append((w, r)) or made)
    first = identify.rate_derivatives.__wrapped__(33.0, 100.0)
    second = identify.rate_derivatives.__wrapped__(33.0, 100.0)
    assert calls == [(33.0, 100.0)]
    for got in (first, second):
        assert isinstance(got, RateDerivatives) and got.wind_kt == 33.0
        for f in ("moment", "gust", "flapping", "flapping_gust"):
            assert getattr(got, f).tobytes() == getattr(made, f).tobytes(), f
    identify.rate_derivatives.__wrapped__(34.0, 100.0)
    assert len(calls) == 2


def test_a_write_failing_midway_leaves_no_entry(cache: Path, tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """A full disk during the write: the result is still returned, and no half entry is left
    for the next process to read (the write goes to a temporary file, renamed when whole)."""
    want = _awkward_arrays()
    compute, calls = _counting(want)
    src = _source(tmp_path, "x = 1\n")

    def full_disk(fh, **arrays) -> None:
        fh.write(b"PK\x03\x04 half a zip")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez", full_disk)
    got = diskcache.cached_arrays("thing", {"a": 1}, [src], compute)
    assert got["x"].tobytes() == want["x"].tobytes()
    assert list((cache / "thing").iterdir()) == []
    monkeypatch.undo()
    monkeypatch.setenv(diskcache.ENV, str(cache))
    diskcache.cached_arrays("thing", {"a": 1}, [src], compute)
    diskcache.cached_arrays("thing", {"a": 1}, [src], compute)
    assert len(calls) == 2  # computed once more (nothing half was read), then stored
