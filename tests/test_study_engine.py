"""The chunked study engine's folder: damaged chunks, interruptions, folders it did not write,
and (Hypothesis) the same bits whatever the chunk size, the thread count and the resumes."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rough_terrain_env import maneuvers
from rough_terrain_env.analysis import study_engine
from rough_terrain_env.analysis.study_engine import ManeuverModel, evaluate

N = 9


@pytest.fixture(scope="module")
def model() -> ManeuverModel:
    # Short stops on fractal terrain: cheap runs whose outputs depend on the row and the seed.
    return ManeuverModel.braking(factors=("ground_friction", "body_mass"), speed=1.5,
                                 settle_time=0.05)


@pytest.fixture(scope="module")
def rows() -> np.ndarray:
    rng = np.random.default_rng(3)
    return np.column_stack([rng.uniform(0.7, 1.2, N), rng.uniform(2.0, 2.6, N)])


SEEDS = np.arange(100, 100 + N, dtype=np.uint64)


@pytest.fixture(scope="module")
def reference(model, rows) -> bytes:
    """The uninterrupted run, in memory, on one thread and in one chunk."""
    r = evaluate(model, rows, SEEDS, chunk_size=N, threads=1, progress=False)
    assert r.failures == 0 and len(set(r.metric.tolist())) == N
    return r.values.tobytes()


class _Stop(Exception):
    pass


def _stop_after(count: int):
    seen = []

    def on_chunk(i: int) -> None:
        seen.append(i)
        if len(seen) == count:
            raise _Stop

    return on_chunk


def _chunks(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("chunk_"))


def test_damaged_chunks_are_run_again_and_counted(tmp_path, model, rows, reference):
    full = evaluate(model, rows, SEEDS, chunk_size=2, out_dir=tmp_path, progress=False)
    assert full.values.tobytes() == reference and full.damaged == [] and full.resumed == 0
    assert _chunks(tmp_path) == [f"chunk_{i:05d}.npz" for i in range(5)]
    chunk = [(tmp_path / f"chunk_{i:05d}.npz") for i in range(5)]
    whole = chunk[1].read_bytes()
    chunk[0].write_bytes(b"")                       # empty (was an uncaught EOFError)
    chunk[1].write_bytes(whole[: len(whole) // 2])  # truncated (was zipfile.BadZipFile)
    chunk[2].write_bytes(whole)                     # the right shape, but chunk 1's rows
    np.savez(chunk[3], values=np.zeros((2, 3), dtype=np.float32), errors=np.array(["", ""]))
    again = evaluate(model, rows, SEEDS, chunk_size=2, out_dir=tmp_path, progress=False)
    assert again.damaged == [0, 1, 2, 3]
    assert again.computed == 8 and again.resumed == 1
    assert again.values.tobytes() == reference
    # The chunks were written again, whole: the next run takes every one from disk.
    last = evaluate(model, rows, SEEDS, chunk_size=2, out_dir=tmp_path, progress=False)
    assert last.computed == 0 and last.damaged == [] and last.values.tobytes() == reference


def test_a_chunk_copied_from_another_study_is_not_used(tmp_path, model, rows, reference):
    other = rows.copy()
    other[:, 0] *= 0.9
    evaluate(model, other, SEEDS, chunk_size=3, out_dir=tmp_path / "other", progress=False)
    evaluate(model, rows, SEEDS, chunk_size=3, out_dir=tmp_path / "mine", progress=False)
    name = "chunk_00001.npz"
    (tmp_path / "mine" / name).write_bytes((tmp_path / "other" / name).read_bytes())
    r = evaluate(model, rows, SEEDS, chunk_size=3, out_dir=tmp_path / "mine", progress=False)
    assert r.damaged == [1] and r.values.tobytes() == reference


def test_an_interrupted_chunk_write_leaves_no_part_behind(tmp_path, model, rows, reference,
                                                          monkeypatch):
    real = np.savez
    calls = []

    def savez_then_ctrl_c(file, **arrays):
        calls.append(file)
        if len(calls) == 2:
            Path(file).write_bytes(b"PK\x03\x04 half of a chunk")
            raise KeyboardInterrupt
        real(file, **arrays)

    monkeypatch.setattr(np, "savez", savez_then_ctrl_c)
    with pytest.raises(KeyboardInterrupt):
        evaluate(model, rows, SEEDS, chunk_size=2, out_dir=tmp_path, progress=False)
    monkeypatch.setattr(np, "savez", real)
    # The first chunk and the retried second one are whole; no temporary file is left.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["chunk_00000.npz", "chunk_00001.npz",
                                                          "manifest.json"]
    r = evaluate(model, rows, SEEDS, chunk_size=2, out_dir=tmp_path, progress=False)
    assert r.damaged == [] and r.computed == N - 4 and r.values.tobytes() == reference


@pytest.mark.usefixtures("python_sigint")
def test_ctrl_c_keeps_every_finished_chunk_and_the_folder_resumes(tmp_path, model, rows,
                                                                   reference):
    def ctrl_c_after_the_second(i: int) -> None:
        if i == 1:
            os.kill(os.getpid(), signal.SIGINT)  # Python raises KeyboardInterrupt right after

    with pytest.raises(KeyboardInterrupt):
        evaluate(model, rows, SEEDS, chunk_size=2, out_dir=tmp_path, progress=False,
                 on_chunk=ctrl_c_after_the_second)
    done = _chunks(tmp_path)
    assert done[:2] == ["chunk_00000.npz", "chunk_00001.npz"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    r = evaluate(model, rows, SEEDS, chunk_size=2, out_dir=tmp_path, progress=False)
    assert r.resumed == 2 * len(done) and r.damaged == []
    assert r.values.tobytes() == reference


def test_ctrl_c_inside_a_simulation_call_keeps_the_chunks_before_it(tmp_path, model, rows,
                                                                     reference, monkeypatch):
    # The core's batch call raises KeyboardInterrupt when Ctrl-C reaches it mid-chunk.
    real = maneuvers.run_batch
    calls = []

    def interrupted(cases, threads=None):
        calls.append(len(cases))
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(cases, threads)

    monkeypatch.setattr(maneuvers, "run_batch", interrupted)
    with pytest.raises(KeyboardInterrupt):
        evaluate(model, rows, SEEDS, chunk_size=2, out_dir=tmp_path, progress=False)
    monkeypatch.setattr(maneuvers, "run_batch", real)
    assert _chunks(tmp_path) == ["chunk_00000.npz", "chunk_00001.npz"]
    r = evaluate(model, rows, SEEDS, chunk_size=2, out_dir=tmp_path, progress=False)
    assert r.computed == N - 4 and r.values.tobytes() == reference


def test_an_interrupted_manifest_write_leaves_a_folder_that_starts_afresh(tmp_path, model,
                                                                          rows, reference,
                                                                          monkeypatch):
    real = study_engine.write_text_atomically

    def interrupted(path, text):
        def write(tmp: Path) -> None:
            tmp.write_text(text[: len(text) // 2])
            raise KeyboardInterrupt

        return study_engine.replace_atomically(path, write)

    monkeypatch.setattr(study_engine, "write_text_atomically", interrupted)
    with pytest.raises(KeyboardInterrupt):
        evaluate(model, rows, SEEDS, chunk_size=2, out_dir=tmp_path, progress=False)
    monkeypatch.setattr(study_engine, "write_text_atomically", real)
    assert list(tmp_path.iterdir()) == []
    r = evaluate(model, rows, SEEDS, chunk_size=2, out_dir=tmp_path, progress=False)
    assert r.values.tobytes() == reference


def test_folders_the_engine_did_not_write_are_refused_untouched(tmp_path, model, rows):
    loose = tmp_path / "loose"
    loose.mkdir()
    (loose / "chunk_00000.npz").write_bytes(b"someone's file")
    with pytest.raises(ValueError, match="chunk files but no manifest"):
        evaluate(model, rows, SEEDS, chunk_size=2, out_dir=loose, progress=False)
    assert sorted(p.name for p in loose.iterdir()) == ["chunk_00000.npz"]
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "manifest.json").write_text('{"name": "my photos"}')
    with pytest.raises(ValueError, match="not the manifest of a chunk folder"):
        evaluate(model, rows, SEEDS, chunk_size=2, out_dir=foreign, progress=False)
    assert (foreign / "manifest.json").read_text() == '{"name": "my photos"}'
    with pytest.raises(ValueError, match="not the manifest"):
        study_engine.remove_chunk_folder(foreign)
    assert (foreign / "manifest.json").exists()
    old = tmp_path / "old"
    evaluate(model, rows, SEEDS, chunk_size=2, out_dir=old, progress=False)
    manifest = json.loads((old / "manifest.json").read_text())
    (old / "manifest.json").write_text(json.dumps({**manifest, "format": 1}))
    with pytest.raises(ValueError, match="format 1"):
        evaluate(model, rows, SEEDS, chunk_size=2, out_dir=old, progress=False)


def test_removing_a_chunk_folder_removes_only_what_the_engine_wrote(tmp_path, model, rows):
    evaluate(model, rows, SEEDS, chunk_size=4, out_dir=tmp_path / "a", progress=False)
    (tmp_path / "a" / ".chunk_00002.4242.tmp.npz").write_bytes(b"left by a killed run")
    (tmp_path / "a" / "notes.txt").write_text("mine")
    (tmp_path / "a" / "chunk_00007.npz").write_bytes(b"not one of the manifest's three")
    removed = study_engine.remove_chunk_folder(tmp_path / "a")
    assert sorted(p.name for p in removed) == [".chunk_00002.4242.tmp.npz", "chunk_00000.npz",
                                               "chunk_00001.npz", "chunk_00002.npz",
                                               "manifest.json"]
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["chunk_00007.npz",
                                                                  "notes.txt"]
    evaluate(model, rows, SEEDS, chunk_size=4, out_dir=tmp_path / "b", progress=False)
    study_engine.remove_chunk_folder(tmp_path / "b")
    assert not (tmp_path / "b").exists()


# --- properties -----------------------------------------------------------------------------

@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(chunk_size=st.integers(1, N + 2), threads=st.sampled_from([None, 1, 2]))
def test_any_chunk_size_and_thread_count_give_the_same_bits(model, rows, reference, chunk_size,
                                                            threads):
    r = evaluate(model, rows, SEEDS, chunk_size=chunk_size, threads=threads, progress=False)
    assert r.values.tobytes() == reference


@settings(max_examples=20, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(chunk_size=st.integers(1, 5), data=st.data())
def test_resumes_at_any_chunk_boundaries_give_the_same_bits(tmp_path_factory, model, rows,
                                                            reference, chunk_size, data):
    folder = tmp_path_factory.mktemp("resume")
    chunks = -(-N // chunk_size)
    # Interrupt after a random number of chunks, several times, each run on its own thread
    # count; then damage a random set of the finished chunks; the last run completes it all.
    stops = data.draw(st.lists(st.integers(1, chunks), max_size=3), label="stops")
    for stop in stops:
        threads = data.draw(st.sampled_from([1, 2]), label="threads")
        try:
            evaluate(model, rows, SEEDS, chunk_size=chunk_size, threads=threads,
                     out_dir=folder, progress=False, on_chunk=_stop_after(stop))
        except _Stop:
            pass
    done = sorted(p for p in folder.iterdir() if p.name.startswith("chunk_"))
    damaged = data.draw(st.lists(st.sampled_from(done), unique=True) if done else st.just([]),
                        label="damaged")
    for p in damaged:
        p.write_bytes(p.read_bytes()[: data.draw(st.integers(0, 200), label="keep")])
    r = evaluate(model, rows, SEEDS, chunk_size=chunk_size, out_dir=folder, progress=False)
    assert r.values.tobytes() == reference
    assert len(r.damaged) == len(damaged)
    assert r.resumed == N - r.computed
