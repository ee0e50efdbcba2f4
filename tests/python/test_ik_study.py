"""The IK study (issue 4, Tsai et al. + Revez): networks, masking, chaining, losses,
Algorithm 1, the correlation table and a tiny `report ik` run. Seconds on one thread."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from armloop.ik import correlation, nets, order, revez_study
from armloop.ik import train as T
from armloop.ik.arms import revez_arm
from armloop.ik.data import uniform_joint_samples


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # conftest.py


DEPENDENT = ("hnn", "rnn", "rnn_sa", "sao")
ORDER7 = (3, 1, 6, 0, 2, 5, 4)


def _net(arch, n=7, width=8, order_=None):
    torch.manual_seed(0)
    return nets.build(arch, n, width, order=order_)


@pytest.mark.parametrize("arch", nets.ARCHITECTURES)
def test_forward_shapes_and_parameter_counts_grow(arch):
    p, t = torch.randn(5, 3), torch.randn(5, 7)
    net = _net(arch, order_=None if arch == "mlp" else ORDER7)
    assert net.teacher_forward(p, t).shape == (5, 7)
    assert net.infer(p).shape == (5, 7)
    assert net(p).shape == (5, 7)
    assert _net(arch, width=16).n_parameters() > net.n_parameters() > 0


@pytest.mark.parametrize("train_mode", [False, True])
@pytest.mark.parametrize("arch", DEPENDENT)
def test_a_joint_cannot_see_later_joints(arch, train_mode):
    """Perturbing the inputs of steps k.. leaves the outputs of steps 0..k unchanged (and does
    change some later one, so the test can fail)."""
    net = _net(arch, order_=ORDER7)
    net.train(train_mode)
    p, t = torch.randn(64, 3), torch.randn(64, 7)
    base = net.teacher_forward(p, t).detach()
    changed_later = False
    for k in range(7):
        t2 = t.clone()
        later = list(ORDER7[k:])
        t2[:, later] += torch.randn(64, len(later))
        out = net.teacher_forward(p, t2).detach()
        earlier = list(ORDER7[:k + 1])
        assert torch.allclose(out[:, earlier], base[:, earlier], atol=1e-6), (arch, k)
        if k < 6:
            changed_later |= not torch.allclose(out[:, list(ORDER7[k + 1:])], base[:, list(ORDER7[k + 1:])])
    assert changed_later


def test_mlp_ignores_the_teacher():
    net = _net("mlp")
    p = torch.randn(4, 3)
    assert torch.equal(net.teacher_forward(p, torch.randn(4, 7)), net.infer(p))


@pytest.mark.parametrize("arch", DEPENDENT)
def test_inference_chains_its_own_outputs(arch):
    net = _net(arch, order_=ORDER7).eval()
    p = torch.randn(16, 3)
    with torch.no_grad():
        q = net.infer(p)
        # fed back as the teacher, its own outputs reproduce themselves...
        assert torch.allclose(net.teacher_forward(p, q), q, atol=1e-5)
        # ...while another teacher (ground truth in training) gives other outputs
        assert not torch.allclose(net.teacher_forward(p, q + 1.0), q, atol=1e-3)


def test_hnn_stage_inputs_are_the_previous_stages_outputs():
    net = nets.HNN(3, width=8, stages=[[2], [0], [1]]).eval()
    p = torch.randn(6, 3)
    with torch.no_grad():
        q = net.infer(p)
        q2 = net.nets[0](p)[:, 0]
        q0 = net.nets[1](torch.cat([p, q2[:, None]], 1))[:, 0]
        q1 = net.nets[2](torch.cat([p, q2[:, None], q0[:, None]], 1))[:, 0]
    assert torch.allclose(q, torch.stack([q0, q1, q2], 1), atol=1e-6)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="permutation"):
        nets.build("rnn", 3, 8, order=[0, 0, 1])
    with pytest.raises(ValueError, match="multiple of 4"):
        nets.build("sao", 3, 6)
    with pytest.raises(ValueError, match="unknown architecture"):
        nets.build("cnn", 3, 8)
    with pytest.raises(ValueError, match="unknown loss"):
        nets.get_loss("mse")


def test_sin2_loss_is_periodic_and_bounded():
    q = torch.linspace(-3.0, 3.0, 101)
    assert float(nets.sin2_loss(q + 2 * math.pi, q)) < 1e-10
    assert float(nets.sin2_loss(q - 4 * math.pi, q)) < 1e-10
    assert float(nets.sin2_loss(q + math.pi, q)) == pytest.approx(1.0, abs=1e-6)
    d = torch.rand(50) * 6
    assert torch.allclose(torch.sin((d + 2 * math.pi) / 2) ** 2, torch.sin(d / 2) ** 2, atol=1e-5)
    # Revez's goal 1.9e-3 is a uniform 5 degrees
    assert nets.sin2_of_degrees(5.0) == pytest.approx(revez_study.PAPER_GOAL, rel=0.01)
    assert float(nets.mae_loss(q + 0.5, q)) == pytest.approx(0.5, abs=1e-6)


def test_algorithm1_greedy_order_on_a_known_cost():
    """Cost: a joint output later costs c_j times its distance from the end; the greedy search
    must put the cheapest joint last and return a permutation, evaluating n + ... + 2 HNNs."""
    c = [5.0, 1.0, 3.0, 4.0, 2.0]
    calls = []

    def evaluate(stages):
        calls.append(stages)
        assert sorted(j for g in stages for j in g) == list(range(5))
        singles = [g[0] for g in stages if len(g) == 1][-(len(stages) - 1):] if len(stages) > 1 else []
        return sum(c[j] * (len(singles) - i) for i, j in enumerate(singles))

    res = order.optimise_order(5, evaluate)
    assert sorted(res.order) == list(range(5))
    assert res.order == [0, 3, 2, 4, 1]
    assert len(calls) == 5 + 4 + 3 + 2
    assert [it["chosen"] for it in res.iterations] == [1, 4, 2, 3]


def test_algorithm1_with_real_hnns_returns_a_permutation():
    q, p = uniform_joint_samples(300, 0, spec=revez_arm(3))
    data = T.StudyData(spec=revez_arm(3), train=T.Split(p[:200], q[:200]), val=T.Split(p[200:], q[200:]),
                       test=T.Split(p[200:], q[200:]))
    cfg = T.TrainConfig(epochs=1, batch=64, lr=0.002)
    res = order.optimise_order(3, lambda st: T.train_one(data, "hnn", 4, cfg, stages=st).errors_m["val"])
    assert sorted(res.order) == [0, 1, 2]
    assert len(res.iterations) == 2


def test_multiple_correlation_known_answers():
    rng = np.random.default_rng(1)
    X = rng.normal(size=(200_000, 3))
    signal = 2.0 * X[:, 0] - X[:, 1]           # variance 5
    y = signal + rng.normal(scale=math.sqrt(5.0), size=len(X))  # R^2 = 0.5
    assert correlation.multiple_correlation(y, X) == pytest.approx(math.sqrt(0.5), abs=0.005)
    assert correlation.multiple_correlation(signal + 3.0, X) == pytest.approx(1.0, abs=1e-9)
    assert correlation.multiple_correlation(rng.normal(size=len(X)), X) < 0.01
    # joint_correlations: q0 linear in p, q1 = q0 + q2 exactly (explained only with the joints)
    p = rng.normal(size=(5000, 3))
    q2 = rng.normal(size=5000)
    q0 = p @ np.array([1.0, -2.0, 0.5])
    q = np.column_stack([q0, q0 + 3 * q2, q2])
    t = correlation.joint_correlations(p, q)
    assert t["R_xyz"][0] == pytest.approx(1.0, abs=1e-9)
    assert t["R_xyz"][2] < 0.05
    assert t["R_xyz&joints"][1] == pytest.approx(1.0, abs=1e-9)
    assert t["improvement"][1] == pytest.approx(t["R_xyz&joints"][1] - t["R_xyz"][1])
    with pytest.raises(ValueError):
        correlation.multiple_correlation(np.ones(3), np.ones((3, 3)))


def test_training_reduces_the_distance_error():
    q, p = uniform_joint_samples(6000, 3, spec=revez_arm(2))
    # one branch of the 2-joint arm (pitch in [0, pi/2), yaw in (-pi/2, pi/2)): single-valued
    keep = (q[:, 1] >= 0) & (q[:, 1] < math.pi / 2) & (np.abs(q[:, 0]) < math.pi / 2)
    q, p = q[keep], p[keep]
    assert len(q) > 600
    data = T.StudyData(spec=revez_arm(2), train=T.Split(p[:400], q[:400]), val=T.Split(p[400:], q[400:]),
                       test=T.Split(p[400:], q[400:]))
    untrained = T.train_one(data, "hnn", 16, T.TrainConfig(epochs=0, batch=128))
    trained = T.train_one(data, "hnn", 16, T.TrainConfig(epochs=60, batch=128, lr=0.004))
    assert trained.errors_m["test"] < untrained.errors_m["test"] / 3


def test_revez_hand_written_gradient_matches_autograd():
    p, q = revez_study.revez_data(3, 50, 0)
    torch.manual_seed(0)
    a = revez_study.RevezNet(3, 5)
    b = revez_study.RevezNet(3, 5)
    b.load_state_dict(a.state_dict())
    with torch.no_grad():
        revez_study._gd(a, p, q, 1, 0.25)
    opt = torch.optim.SGD(b.parameters(), lr=0.25)
    nets.sin2_loss(b(p), q).backward()
    opt.step()
    for x, y in zip(a.parameters(), b.parameters()):
        assert torch.allclose(x, y, atol=1e-6)


def test_report_ik_tiny_writes_every_file(tmp_path):
    from armloop.ik import report

    res = report.run_report(tmp_path, budget="tiny", log=lambda s: None)
    for name in ("report.md", "results.json", "runs.jsonl", "figure11.png", "figure12.png", "figure13.png",
                 "revez_fig6_1.png", "revez_fig6_2.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    saved = json.loads((tmp_path / "results.json").read_text())
    assert set(saved["figure_11"]) == set(nets.ARCHITECTURES)
    assert sorted(saved["order_search"]["order"]) == list(range(7))
    assert "joint_dependency_error_pct_of_best_mlp" in saved["ratios"]
    assert len(saved["table_2"]["R_xyz"]) == 7
    assert [r["joints"] for r in saved["revez"]["figure_6_1"]] == [1, 2]
    md = (tmp_path / "report.md").read_text()
    for needle in ("Figure 11", "55.4 %", "19.5 %", "Table 2", "Figure 6.1"):
        assert needle in md
    # resumable: a second run trains nothing new and gives the same numbers
    lines = (tmp_path / "runs.jsonl").read_text().count("\n")
    again = report.run_report(tmp_path, budget="tiny", log=lambda s: None)
    assert (tmp_path / "runs.jsonl").read_text().count("\n") == lines
    assert again["ratios"] == res["ratios"]


def test_report_ik_cli_refuses_a_bad_budget():
    from typer.testing import CliRunner

    from armloop.cli import app

    r = CliRunner().invoke(app, ["report", "ik", "--budget", "huge"])
    assert r.exit_code == 2
    assert "--budget must be one of" in r.output
