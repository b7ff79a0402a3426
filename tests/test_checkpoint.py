"""Checkpoint / restart (issue 3): a stopped and resumed run is bitwise identical to an uninterrupted
one; a corrupt, truncated or mismatched checkpoint is refused with a DataError naming the file."""

from __future__ import annotations

import math
import os
import signal

import numpy as np
import pytest

from surfsph.errors import DataError
from surfsph.sph import runner
from surfsph.sph.checkpoint import load_checkpoint, save_checkpoint

pytestmark = pytest.mark.usefixtures("single_thread")

T_END = 0.04  # s: about 500 steps of the a/dx = 10 dam break, past the collapse's start
HASH = "cfg-0001"


def _final_state(sim):
    return {k: getattr(sim, k).copy() for k in ("pos", "vel", "rho", "mass")} | {"time_s": sim.time_s,
                                                                                "step": sim.step}


@pytest.mark.parametrize("integrator,walls,sps,correction,images,refresh", [
    ("predictor_corrector", "particles", "prepass", "none", "none", 1),
    ("verlet", "particles", "prepass", "none", "none", 1),
    ("predictor_corrector", "analytic", "lagged", "none", "none", 1),
    # the stress held between refreshes every 7th step: the restart (at a rebuild, every 10 steps)
    # lands between two refreshes and must hold the checkpointed τ until the next one
    ("verlet", "analytic", "lagged", "none", "none", 7),
    ("predictor_corrector", "particles", "prepass", "kgc", "none", 1),  # its matrices are per-evaluation temporaries
    ("predictor_corrector", "analytic", "prepass", "none", "mirror", 1),  # the images: a pass on the state
])
def test_restart_is_bitwise_identical(physics, make_dambreak, tmp_path, integrator, walls, sps, correction, images,
                                      refresh):
    physics["integrator"] = integrator
    physics["boundary_model"] = walls
    physics["wall_images"] = images
    physics["sps"]["coupling"] = sps  # the lagged stress is part of the checkpointed state
    physics["sps"]["refresh_interval_steps"] = refresh
    physics["gradient_correction"]["mode"] = correction
    # uninterrupted run (with a checkpoint path too, so that both end with the same final rebuild)
    ref = make_dambreak(physics, a_over_dx=10)
    assert runner.run(ref, T_END, checkpoint_path=tmp_path / "ref.npz", config_hash=HASH,
                      progress_interval_wall_s=1e9)
    expected = _final_state(ref)
    # interrupted: stop at the first rebuild after step 137, then a brand-new Simulation resumes
    ck = tmp_path / "run.npz"
    first = make_dambreak(physics, a_over_dx=10)
    assert not runner.run(first, T_END, checkpoint_path=ck, config_hash=HASH, stop_at_step=137,
                          progress_interval_wall_s=1e9)
    assert 137 <= first.step < 160 and ck.exists()
    second = make_dambreak(physics, a_over_dx=10)
    assert runner.resume_if_possible(second, ck, HASH)
    assert second.step == first.step and second.time_s == first.time_s
    assert runner.run(second, T_END, checkpoint_path=ck, config_hash=HASH, progress_interval_wall_s=1e9)
    got = _final_state(second)
    assert got["step"] == expected["step"] and got["time_s"] == expected["time_s"]
    for k in ("pos", "vel", "rho", "mass"):
        assert np.array_equal(got[k], expected[k]), k


def test_resume_without_checkpoint_is_a_fresh_start(physics, make_dambreak, tmp_path):
    sim = make_dambreak(physics, a_over_dx=10)
    assert not runner.resume_if_possible(sim, tmp_path / "none.npz", HASH)
    assert sim.step == 0


@pytest.fixture
def checkpoint(physics, make_dambreak, tmp_path):
    sim = make_dambreak(physics, a_over_dx=10)
    path = tmp_path / "checkpoint.npz"
    runner.write_checkpoint(sim, path, HASH)
    return path


def _flip(path, offset):
    raw = bytearray(path.read_bytes())
    raw[offset] ^= 0xFF
    path.write_bytes(bytes(raw))


def test_flipped_byte_in_data_refused(checkpoint):
    raw = checkpoint.read_bytes()
    _flip(checkpoint, len(raw) // 2)
    with pytest.raises(DataError, match=str(checkpoint).replace(".", r"\.")):
        load_checkpoint(checkpoint, HASH)


def test_every_single_byte_flip_refused_or_harmless(tmp_path):
    """Flipping any one byte of a small checkpoint either raises DataError (naming the file) or, when
    the byte is zip metadata the reader ignores (timestamps, ...), yields the original arrays exactly:
    the SHA-256 covers every array.  (zipfile raises NotImplementedError / RuntimeError for a flipped
    compression-method or flag field; those are DataErrors too.)"""
    rng = np.random.default_rng(0)
    state = {"pos": rng.random((20, 2)), "rho": rng.random(20), "time_s": np.asarray(0.25)}
    good = tmp_path / "good.npz"
    save_checkpoint(good, state, HASH)
    raw = good.read_bytes()
    bad = tmp_path / "bad.npz"
    for i in range(len(raw)):
        b = bytearray(raw)
        b[i] ^= 0xFF
        bad.write_bytes(bytes(b))
        try:
            loaded = load_checkpoint(bad, HASH)
        except DataError as exc:
            assert str(bad) in str(exc)
            continue
        for k, v in state.items():
            assert np.array_equal(loaded[k], v)


@pytest.mark.parametrize("fraction", [0.0, 0.1, 0.5, 0.99])
def test_truncated_checkpoint_refused(checkpoint, fraction):
    raw = checkpoint.read_bytes()
    checkpoint.write_bytes(raw[: int(len(raw) * fraction)])
    with pytest.raises(DataError) as err:
        load_checkpoint(checkpoint, HASH)
    assert str(checkpoint) in str(err.value)


def test_config_mismatch_refused(checkpoint, physics, make_dambreak):
    with pytest.raises(DataError) as err:
        load_checkpoint(checkpoint, "another-hash")
    assert str(checkpoint) in str(err.value) and "another-hash" in str(err.value)
    # through the runner, too
    sim = make_dambreak(physics, a_over_dx=10)
    with pytest.raises(DataError, match="config"):
        runner.resume_if_possible(sim, checkpoint, "another-hash")


def test_scene_mismatch_refused(checkpoint, physics, make_dambreak):
    """Same config hash but a different particle count: refused by resume_if_possible, naming the file."""
    sim = make_dambreak(physics, a_over_dx=12)
    with pytest.raises(DataError) as err:
        runner.resume_if_possible(sim, checkpoint, HASH)
    assert str(checkpoint) in str(err.value)


def test_not_a_checkpoint_refused(tmp_path):
    p = tmp_path / "other.npz"
    np.savez(p, a=np.arange(3))
    with pytest.raises(DataError, match="not a surfsph checkpoint"):
        load_checkpoint(p, HASH)
    q = tmp_path / "text.npz"
    q.write_text("hello")
    with pytest.raises(DataError, match=str(q).replace(".", r"\.")):
        load_checkpoint(q, HASH)


def test_checkpoint_is_atomic_on_failure(tmp_path, monkeypatch):
    """A failure while writing leaves the previous checkpoint in place (atomic_path)."""
    state = {"x": np.arange(4.0)}
    p = tmp_path / "c.npz"
    save_checkpoint(p, state, HASH)
    before = p.read_bytes()

    def boom(*a, **k):
        raise RuntimeError("killed")

    monkeypatch.setattr(np, "savez", boom)
    with pytest.raises(RuntimeError):
        save_checkpoint(p, {"x": np.arange(5.0)}, HASH)
    assert p.read_bytes() == before
    assert sorted(x.name for x in tmp_path.iterdir()) == ["c.npz"]
    assert math.isfinite(load_checkpoint(p, HASH)["x"].sum())


class _SignalOnFirstSample:
    """A sampler that sends SIGINT to this process when the run takes its first sample."""

    def __init__(self):
        self.sent = False

    def sample(self, index, t, pos, vel, rho, p, mass, cell_start):  # noqa: ARG002
        if not self.sent:
            self.sent = True
            os.kill(os.getpid(), signal.SIGINT)

    def flush(self):
        pass


def test_signal_without_checkpoint_stops_at_once(physics, make_dambreak):
    """A run with nothing to checkpoint to (tests, stability sweeps) stops at a signal right away."""
    sim = make_dambreak(physics, a_over_dx=10, sample_interval_s=1e-3)
    sim.add_sampler(_SignalOnFirstSample())
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt):
        runner.run(sim, 0.05, progress_interval_wall_s=1e9)
    assert sim.time_s < 0.05
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before  # handlers restored


def test_signal_with_checkpoint_stops_at_the_next_rebuild(physics, make_dambreak, tmp_path):
    sim = make_dambreak(physics, a_over_dx=10, sample_interval_s=1e-3)
    sim.add_sampler(_SignalOnFirstSample())
    assert not runner.run(sim, 0.05, checkpoint_path=tmp_path / "c.npz", config_hash=HASH,
                          progress_interval_wall_s=1e9)
    assert sim.stop_reason == "SIGINT" and (tmp_path / "c.npz").exists() and sim.time_s < 0.05
