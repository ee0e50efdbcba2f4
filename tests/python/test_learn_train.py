"""The recurrent inverse-dynamics networks: model contract, training, evaluation.

All on synthetic data (armloop.learn.synthetic: the firmware's sines:SEED
motions with the exact torque of the simulated arm), small enough for 2 CPU
cores. Training runs on one thread: on a busy 2-core machine two torch
threads were measured 15x slower than one (each waits for the other at every
op), while one thread gives up 20-30 % of an idle machine's speed.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import torch

from armloop.learn import evaluate as ev
from armloop.learn import models, synthetic, train, twolink
from armloop.learn.dataset import load_dataset


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # conftest.py


def _tiny_dataset():
    """3 x 2 s training trajectories, no test split: for reproducibility and resume."""
    return synthetic.make_dataset(n_train=3, n_test=0, duration_s=2.0)


def _tiny_config(**kw):
    """The fast config, shortened to 4 epochs with a checkpoint every 2."""
    return dataclasses.replace(train.get_config("fast"), epochs=4, checkpoint_every=2, **kw)


def _same_weights(a: torch.nn.Module, b: torch.nn.Module) -> bool:
    sa, sb = a.state_dict(), b.state_dict()
    return sa.keys() == sb.keys() and all(torch.equal(sa[k].cpu(), sb[k].cpu()) for k in sa)


# --------------------------------------------------------------------------- synthetic data

def test_splitmix64_matches_the_reference_generator():
    # Vigna's splitmix64.c from state 0: the first outputs.
    rng = synthetic.SplitMix64(0)
    assert [rng.next() for _ in range(3)] == [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F]


def test_synthetic_trajectory_is_consistent():
    tr = synthetic.sines_trajectory(1, duration_s=3.0)
    # dq and qdd are the derivatives of q (central differences, 1 ms)
    dq_fd = (tr.q[2:] - tr.q[:-2]) / 0.002
    qdd_fd = (tr.dq[2:] - tr.dq[:-2]) / 0.002
    assert np.abs(dq_fd - tr.dq[1:-1]).max() < 1e-4
    # the jerk jumps where the 1 s fade-in ends (the quintic smoothstep is C2), so the
    # difference quotient is only first-order accurate there
    err = np.abs(qdd_fd - tr.qdd[1:-1]).max(axis=1)
    near_kink = np.abs(tr.t[1:-1] - 1.0) < 0.003
    assert err[~near_kink].max() < 1e-4 and err[near_kink].max() < 2e-2
    # starts at rest at the sim's start pose; tau is rigid body + the sim's friction
    np.testing.assert_allclose(tr.q[0], synthetic.Q0, atol=1e-12)
    np.testing.assert_allclose(tr.dq[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(tr.tau - twolink.inverse_dynamics(tr.q, tr.dq, tr.qdd),
                               twolink.friction(tr.dq), atol=1e-9)


def test_synthetic_dataset_round_trips_through_load_dataset(tmp_path):
    ds = synthetic.make_dataset(n_train=2, n_test=1, duration_s=1.0)
    synthetic.write_dataset(ds, tmp_path / "ds")
    back = load_dataset(tmp_path / "ds")   # verifies dataset_sha256 against the files
    assert back.meta["dataset_sha256"] == ds.meta["dataset_sha256"]
    assert [t.name for t in back.train] == ["sines_1001", "sines_1002"] and back.test[0].name == "sines_1"
    np.testing.assert_array_equal(back.train[1].features(), ds.train[1].features())
    assert back.train[0].features().shape == (1000, 6) and back.train[0].targets().shape == (1000, 2)


# --------------------------------------------------------------------------- the model

@pytest.mark.parametrize("cell,gates", [("lstm", 4), ("gru", 3)])
def test_model_contract(cell, gates):
    torch.manual_seed(0)
    m = models.InverseDynamicsRNN(cell)
    assert isinstance(m.rnn, torch.nn.LSTM if cell == "lstm" else torch.nn.GRU)
    assert (m.rnn.num_layers, m.rnn.hidden_size, m.rnn.batch_first, m.rnn.bidirectional) == (1, 200, True, False)
    assert m.rnn.weight_ih_l0.shape == (gates * 200, 6) and m.rnn.weight_hh_l0.shape == (gates * 200, 200)
    assert m.rnn.bias_ih_l0.shape == m.rnn.bias_hh_l0.shape == (gates * 200,)
    assert isinstance(m.fc, torch.nn.Linear) and m.fc.weight.shape == (50, 200)
    assert isinstance(m.dropout, torch.nn.Dropout) and m.dropout.p == 0.5
    assert isinstance(m.head, torch.nn.Linear) and m.head.weight.shape == (2, 50)
    # exactly these layers: no activation between fc and head (the paper's MATLAB stack)
    assert [name for name, _ in m.named_children()] == ["rnn", "fc", "dropout", "head"]
    for name, n in (("input_mean", 6), ("input_std", 6), ("output_mean", 2), ("output_std", 2)):
        buf = dict(m.named_buffers())[name]
        assert buf.shape == (n,) and buf.dtype == torch.float32
    # MATLAB's initialisation: Glorot input and fc weights, orthogonal recurrent, unit forget bias
    for w in (m.rnn.weight_ih_l0.detach(), m.fc.weight.detach(), m.head.weight.detach()):
        bound = math.sqrt(6.0 / (w.shape[0] + w.shape[1]))
        assert float(w.abs().max()) <= bound and float(w.abs().max()) > 0.9 * bound
    w_hh = m.rnn.weight_hh_l0.detach()
    torch.testing.assert_close(w_hh.T @ w_hh, torch.eye(200), atol=1e-4, rtol=0)
    b = m.rnn.bias_ih_l0.detach() + m.rnn.bias_hh_l0.detach()
    expected = torch.zeros(gates * 200)
    if cell == "lstm":
        expected[200:400] = 1.0
    torch.testing.assert_close(b, expected)

    x = torch.randn(3, 17, 6)
    tau, state = m(x)
    assert tau.shape == (3, 17, 2)
    if cell == "lstm":
        assert state[0].shape == state[1].shape == (1, 3, 200)
    else:
        assert state.shape == (1, 3, 200)
    tau1, _ = m.step(x[:, 0], None)
    assert tau1.shape == (3, 2)


def test_normalisation_round_trip():
    torch.manual_seed(0)
    m = models.InverseDynamicsRNN("lstm").eval()
    ds = synthetic.make_dataset(n_train=2, n_test=0, duration_s=2.0)
    x = np.concatenate([t.features() for t in ds.train])
    y = np.concatenate([t.targets() for t in ds.train])
    m.fit_normalisation(x, y)
    np.testing.assert_allclose(m.input_mean.numpy(), x.mean(0), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(m.input_std.numpy(), x.std(0), rtol=1e-6)
    np.testing.assert_allclose(m.output_std.numpy(), y.std(0), rtol=1e-6)
    xt, yt = torch.as_tensor(x, dtype=torch.float32), torch.as_tensor(y, dtype=torch.float32)
    z = m.normalise_input(xt)
    torch.testing.assert_close(z.mean(0), torch.zeros(6), atol=1e-4, rtol=0)
    torch.testing.assert_close(z.std(0, unbiased=False), torch.ones(6), atol=1e-4, rtol=0)
    torch.testing.assert_close(m.denormalise_output(m.normalise_output(yt)), yt, atol=1e-4, rtol=1e-6)
    # forward() = de-normalised forward_normalised() of normalised inputs
    with torch.no_grad():
        tau, _ = m(xt[None, :100])
        y_n, _ = m.forward_normalised(z[None, :100])
    torch.testing.assert_close(tau, m.denormalise_output(y_n))
    # the statistics travel with the state dict
    assert {"input_mean", "input_std", "output_mean", "output_std"} <= set(m.state_dict())
    # a constant feature (zero std) does not divide by zero
    m.set_normalisation(np.zeros(6), np.zeros(6), [0, 0], [1, 1])
    assert torch.all(m.input_std == 1.0)


@pytest.mark.parametrize("cell", ["lstm", "gru"])
def test_step_streaming_equals_forward(cell):
    torch.manual_seed(1)
    m = models.InverseDynamicsRNN(cell).eval()
    m.set_normalisation(np.full(6, 0.1), np.full(6, 2.0), [3.0, -1.0], [10.0, 4.0])
    x = torch.randn(2, 300, 6)
    with torch.no_grad():
        tau_seq, state_seq = m(x)
        state, steps = None, []
        for k in range(x.shape[1]):
            tau_k, state = m.step(x[:, k], state)
            steps.append(tau_k)
    torch.testing.assert_close(torch.stack(steps, 1), tau_seq, atol=2e-5, rtol=1e-5)
    # and a sequence split in two, carrying the state, is the same sequence
    with torch.no_grad():
        a, s = m(x[:, :120])
        b, _ = m(x[:, 120:], s)
    torch.testing.assert_close(torch.cat([a, b], 1), tau_seq, atol=2e-5, rtol=1e-5)
    # evaluate's two modes agree
    feats = x[0].numpy().astype(np.float64)
    np.testing.assert_allclose(ev.predict(m, feats, mode="step"), ev.predict(m, feats, mode="sequence"),
                               atol=5e-5)


def test_save_load_model_round_trip(tmp_path):
    torch.manual_seed(2)
    m = models.InverseDynamicsRNN("gru")
    m.set_normalisation(np.arange(6) * 0.5, np.arange(1, 7), [1.0, 2.0], [3.0, 4.0])
    meta = {"config": {"name": "x"}, "dataset_sha256": "ab" * 32, "seed": 7, "metrics": {"rmse_nm": [1.0, 2.0]}}
    path = models.save_model(m, tmp_path / "m.pt", meta)
    back, meta_back = models.load_model(path)
    assert back.cell == "gru" and back.sizes == m.sizes and not back.training
    assert _same_weights(m, back)
    assert meta_back["seed"] == 7 and meta_back["dataset_sha256"] == "ab" * 32
    assert meta_back["metrics"] == {"rmse_nm": [1.0, 2.0]} and meta_back["config"] == {"name": "x"}
    assert meta_back["torch_version"] == str(torch.__version__) and "git_commit" in meta_back
    x = torch.randn(1, 20, 6)
    m.eval()
    with torch.no_grad():
        torch.testing.assert_close(m(x)[0], back(x)[0])
    torch.save({"format": "something else"}, tmp_path / "bad.pt")
    with pytest.raises(ValueError, match="not an armloop model file"):
        models.load_model(tmp_path / "bad.pt")


# --------------------------------------------------------------------------- training

@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny_a")
    res = train.train(_tiny_dataset(), "lstm", _tiny_config(), out, seed=3, device="cpu", threads=1, quiet=True)
    return out, res


def test_reproducible_from_seed(tiny_run, tmp_path):
    out_a, res_a = tiny_run
    res_b = train.train(_tiny_dataset(), "lstm", _tiny_config(), tmp_path / "b", seed=3, device="cpu", threads=1, quiet=True)
    assert _same_weights(res_a.model, res_b.model)
    assert [h["loss"] for h in res_a.history] == [h["loss"] for h in res_b.history]
    a, _ = models.load_model(out_a / "model.pt")
    b, _ = models.load_model(tmp_path / "b" / "model.pt")
    assert _same_weights(a, b)
    # and the seed matters
    res_c = train.train(_tiny_dataset(), "lstm", dataclasses.replace(_tiny_config(), epochs=1), tmp_path / "c",
                        seed=4, device="cpu", threads=1, quiet=True)
    assert not torch.equal(res_c.model.rnn.weight_ih_l0, res_a.model.rnn.weight_ih_l0)


def test_outputs_and_resume_from_checkpoint(tiny_run, tmp_path):
    out_a, res_a = tiny_run
    assert sorted(p.name for p in (out_a / "checkpoints").iterdir()) == ["epoch_0002.pt", "epoch_0004.pt"]
    assert (out_a / "best.pt").exists() and (out_a / "model.pt").exists()
    log = json.loads((out_a / "train_log.json").read_text())
    assert [e["epoch"] for e in log["epochs"]] == [1, 2, 3, 4]
    assert log["seed"] == 3 and log["config"]["epochs"] == 4 and log["dt"] == 0.001
    assert log["dataset_sha256"] == _tiny_dataset().meta["dataset_sha256"]
    assert all(e["samples_per_s"] > 0 and e["val_loss"] is not None for e in log["epochs"])
    best, best_meta = models.load_model(out_a / "best.pt")
    assert best_meta["epoch"] == log["best_epoch"]
    assert best_meta["val_loss"] == min(e["val_loss"] for e in log["epochs"])
    _, final_meta = models.load_model(out_a / "model.pt")
    assert final_meta["epoch"] == 4 and final_meta["seed"] == 3 and final_meta["config"]["name"] == "fast"

    # resuming from epoch 2 ends exactly where the uninterrupted run ended
    res_r = train.train(_tiny_dataset(), "lstm", _tiny_config(), tmp_path / "r", seed=3, device="cpu", threads=1,
                        quiet=True, resume=out_a / "checkpoints" / "epoch_0002.pt")
    assert [h["epoch"] for h in res_r.history] == [1, 2, 3, 4]
    assert [h["loss"] for h in res_r.history] == [h["loss"] for h in res_a.history]
    assert _same_weights(res_r.model, res_a.model)
    # a checkpoint loads as a model too
    ck, _ = models.load_model(out_a / "checkpoints" / "epoch_0004.pt")
    assert _same_weights(ck, res_a.model)
    with pytest.raises(ValueError, match="another config"):
        train.train(_tiny_dataset(), "lstm", _tiny_config(window=32), tmp_path / "w", seed=3, device="cpu", threads=1,
                    quiet=True, resume=out_a / "checkpoints" / "epoch_0002.pt")
    with pytest.raises(ValueError, match="seed"):
        train.train(_tiny_dataset(), "lstm", _tiny_config(), tmp_path / "s", seed=9, device="cpu", threads=1, quiet=True,
                    resume=out_a / "checkpoints" / "epoch_0002.pt")


def test_fast_training_learns_the_inverse_dynamics(tmp_path):
    """The fast config on 6 x 4 s of synthetic data (a few seconds on 2 cores): the loss
    falls clearly and the network, streamed from zero state over a held-out trajectory
    (sines:1), explains > 80 % of each joint's torque variance (measured: ~93-96 %)."""
    ds = synthetic.make_dataset(n_train=6, n_test=1, duration_s=4.0)
    res = train.train(ds, "lstm", "fast", tmp_path, seed=0, device="cpu", threads=1, quiet=True)
    losses = [h["loss"] for h in res.history]
    vals = [h["val_loss"] for h in res.history]
    print(f"\n[fast lstm] train loss {losses[0]:.4f} -> {losses[-1]:.4f}, val {vals[0]:.4f} -> {vals[-1]:.4f}, "
          f"{np.mean([h['samples_per_s'] for h in res.history]):,.0f} samples/s")
    assert losses[-1] < 0.3 * losses[0]
    assert min(vals) < 0.1   # normalised MSE: < 10 % of the torque variance left on the validation tails
    o = res.metrics["overall"]
    print(f"[fast lstm] test RMSE {o['network']['rmse_nm']} N m, variance explained "
          f"{o['network']['variance_explained']} (nominal model: {o['nominal']['variance_explained']})")
    assert min(o["network"]["variance_explained"]) > 0.80
    assert json.loads((tmp_path / "train_log.json").read_text())["test_metrics"]["model.pt"]["variance_explained"]


def test_evaluate_metrics_and_nominal_baseline():
    ds = synthetic.make_dataset(n_train=0, n_test=2, duration_s=1.0)
    torch.manual_seed(0)
    m = models.InverseDynamicsRNN("gru")
    res = ev.evaluate(m, ds.test, mode="sequence")
    assert res["samples"] == 2000 and [t["name"] for t in res["trajectories"]] == ["sines_1", "sines_2"]
    # the nominal model misses exactly the friction
    fr = np.concatenate([twolink.friction(t.dq) for t in ds.test])
    np.testing.assert_allclose(res["overall"]["nominal"]["rmse_nm"], np.sqrt((fr**2).mean(0)), rtol=1e-9)
    # a perfect predictor explains everything
    s = ev._stats(ds.test[0].tau, ds.test[0].tau)
    assert s["rmse_nm"] == [0.0, 0.0] and s["variance_explained"] == [1.0, 1.0]
    # pooled SSE/SST are the sums of the per-trajectory ones
    for key in ("sse",):
        np.testing.assert_allclose(res["overall"]["network"][key],
                                   np.sum([t["network"][key] for t in res["trajectories"]], axis=0))
    json.dumps(res)   # JSON-serialisable


def test_cli_train_and_evaluate(tmp_path):
    from typer.testing import CliRunner

    from armloop.cli import app

    synthetic.write_synthetic_dataset(tmp_path / "ds", n_train=2, n_test=1, duration_s=1.0)
    runner = CliRunner()
    r = runner.invoke(app, ["train", "--dataset", str(tmp_path / "ds"), "--model", "gru", "--config", "fast",
                            "--out", str(tmp_path / "run"), "--seed", "0", "--epochs", "1", "--device", "cpu",
                            "--threads", "1"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "run" / "model.pt").exists() and (tmp_path / "run" / "evaluation.json").exists()
    r = runner.invoke(app, ["evaluate", "--model", str(tmp_path / "run" / "model.pt"), "--dataset",
                            str(tmp_path / "ds"), "--out", str(tmp_path / "eval.json")])
    assert r.exit_code == 0, r.output
    report = json.loads((tmp_path / "eval.json").read_text())
    assert report["mode"] == "step" and report["cell"] == "gru" and report["samples"] == 1000
    assert "overall" in report and "variance explained" not in report


def test_cuda_path(tmp_path):
    if not torch.cuda.is_available():
        pytest.skip("no CUDA device on this machine: the GPU training path is not exercised here")
    res = train.train(_tiny_dataset(), "lstm", dataclasses.replace(_tiny_config(), epochs=2), tmp_path,
                      seed=3, device="cuda", quiet=True)
    assert res.log["device"] == "cuda" and all(math.isfinite(h["loss"]) for h in res.history)
    m, meta = models.load_model(tmp_path / "model.pt")   # CPU tensors on disk
    assert meta["device"] == "cuda" and m.rnn.weight_ih_l0.device.type == "cpu"
    res2 = train.train(_tiny_dataset(), "lstm", dataclasses.replace(_tiny_config(), epochs=2), tmp_path / "b",
                       seed=3, device="cuda", quiet=True)
    print(f"\n[cuda] repeat run identical: {_same_weights(res.model, res2.model)}")
