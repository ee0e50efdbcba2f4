"""`armloop ik-seed`: data -> train the IK seed network -> int8 -> headers.

Deterministic for a given configuration and repository state (one torch thread,
seeded generators, fixed epochs): the headers differ only when something that
made them did. Run outputs (model, metrics.json, plots) go to --out; the
headers to firmware/models/ (tsai7_ik_{f32,s8}.h and their _vectors.h).
"""

from __future__ import annotations

import json
import platform
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np
import torch

from armloop import paths
from armloop.ik import data as data_mod
from armloop.ik.arms import TSAI7
from armloop.ik.kinematics import fk_position
from armloop.ik.seed_export import write_headers
from armloop.ik.seed_intref import quantize_seed, run_s8
from armloop.ik.seednet import (IkSeedNet, SeedTrainConfig, distance_errors_m, error_summary_mm, predict,
                                train_seed)

DEFAULT_HEADER_DIR = paths.REPO_ROOT / "firmware" / "models"
N_VECTOR_TARGETS = 32


@dataclass
class SeedRunConfig:
    name: str = "tsai7_ik"
    n_train: int = 60_000      # drawn uniform-joint targets (those the branch IK misses are dropped)
    n_eval: int = 20_000       # held-out targets FK(q uniform), another seed
    data_seed: int = 1
    n_calib: int = 20_000      # training targets the s8 scales are calibrated on
    train: SeedTrainConfig = field(default_factory=SeedTrainConfig)


def vector_targets(p_eval: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Fixed harness targets: the hanging arm's end point, the shoulder, an unreachable point,
    a bottle location of the demonstrations, then held-out targets (float32)."""
    hang = fk_position(TSAI7, torch.zeros(1, 7, dtype=torch.float64)).numpy()[0]
    special = np.array([hang, [0.0, 0.0, 0.0], [0.0, 0.0, 1.5], data_mod.bottle_locations()[0][4]])
    t = np.concatenate([special, p_eval[: N_VECTOR_TARGETS - len(special)]]).astype(np.float32)
    return t, ["q = 0 end point", "shoulder origin", "unreachable (0, 0, 1.5) m", "bottle location 4",
               f"held-out targets 0..{N_VECTOR_TARGETS - len(special) - 1}"]


def _fmt(m: dict) -> str:
    return (f"mean {m['mean_mm']:.2f} mm, median {m['median_mm']:.2f} mm, p90 {m['p90_mm']:.2f} mm, "
            f"p99 {m['p99_mm']:.2f} mm, max {m['max_mm']:.1f} mm over {m['n']} targets")


def run(out_dir: Path, header_dir: Path = DEFAULT_HEADER_DIR, cfg: Optional[SeedRunConfig] = None,
        command: str = "armloop ik-seed", log=print) -> dict:
    from armloop.learn.models import git_commit

    cfg = cfg or SeedRunConfig()
    torch.set_num_threads(1)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    ws = data_mod.uniform_workspace_targets(cfg.n_train, cfg.data_seed)
    log(f"[ik-seed] training targets: {len(ws.p)} of {ws.n_drawn}, {ws.n_filled} off the rest-pose branch "
        f"({time.perf_counter() - t0:.0f} s)")
    q_eval_true, p_eval = data_mod.uniform_joint_samples(cfg.n_eval, cfg.data_seed + 1)
    model, info = train_seed(ws.p, ws.q, cfg.train, log=log)
    qs = quantize_seed(model, ws.p[: cfg.n_calib])

    f32 = error_summary_mm(distance_errors_m(TSAI7, predict(model, p_eval), p_eval))
    q_s8, _ = run_s8(qs, p_eval)
    s8 = error_summary_mm(distance_errors_m(TSAI7, q_s8.astype(np.float32).astype(np.float64), p_eval))
    log(f"[ik-seed] held-out f32: {_fmt(f32)}")
    log(f"[ik-seed] held-out s8:  {_fmt(s8)}")

    commit = git_commit()
    targets, target_notes = vector_targets(p_eval)
    common = [
        f"command: {command}",
        "arm: tsai7 (Tsai et al. Table 1, standard DH; limits of docs/ik.md); q7 does not move the end point "
        "and is left at q_default",
        f"training data: armloop.ik.data.uniform_workspace_targets(n={cfg.n_train}, seed={cfg.data_seed}): "
        f"{len(ws.p)} targets of {ws.n_drawn} (p = FK(q uniform in the limits); labels = posture-biased "
        f"DLS from the rest pose {data_mod.REST_POSE_DEG} deg, one consistent branch, for "
        f"{len(ws.p) - ws.n_filled}; the {ws.n_filled} that branch misses by > 0.1 mm labelled from their "
        f"sampled q pulled toward the rest pose)",
        f"held-out data: armloop.ik.data.uniform_joint_samples(n={cfg.n_eval}, seed={cfg.data_seed + 1}) "
        "(every target reachable; none dropped)",
        f"network: {model.describe()}, ReLU hidden layers, {model.n_params()} parameters",
        "training config: " + json.dumps(asdict(cfg.train), sort_keys=True),
        f"final training loss: {info['loss_history'][-1]:.6g}",
        f"measured accuracy (distance |FK(q_seed) - target|) on the held-out targets, f32 (torch): {_fmt(f32)}",
        f"measured accuracy, s8 (integer reference armloop.ik.seed_intref.run_s8): {_fmt(s8)}",
        f"git commit: {commit or '(unknown: not a git checkout)'}",
        f"exporter: torch {torch.__version__}, numpy {np.__version__}, python {platform.python_version()}",
    ]
    cal = qs.calibration
    s8_lines = [f"quantisation: int8 per-row symmetric weights, int32 biases, ReLU on int8 (docs/nn_runtime.md "
                f"arithmetic); calibrated on the first {cal['targets']} training targets"]
    for i, sc in enumerate(cal["stages"]):
        s8_lines.append(f"  stage {i}: s_x = {sc['z_abs_p']:.9g} / 127 (99.99th percentile of |z|); hidden output "
                        f"scales {', '.join('%.9g' % v for v in sc['hidden_scales'])} (max post-ReLU / 127)")
    vec_lines = ["golden vectors (tests/python/test_ik_seed_export.py runs them through the C runtime)",
                 "targets: " + "; ".join(target_notes), *common]
    files = write_headers(Path(header_dir), cfg.name, model, qs, targets, common, common + s8_lines, vec_lines)

    torch.save({"state_dict": model.state_dict(), "stages": model.stage_joints, "hidden": model.hidden,
                "config": asdict(cfg)}, out_dir / "seed_model.pt")
    metrics = {"f32_heldout": f32, "s8_heldout": s8, "n_train_kept": int(len(ws.p)), "n_train_drawn": ws.n_drawn,
               "n_train_filled": ws.n_filled,
               "n_params": model.n_params(), "architecture": model.describe(), "train_seconds": info["train_seconds"],
               "total_seconds": time.perf_counter() - t0, "config": asdict(cfg), "git_commit": commit,
               "files": {k: str(v) for k, v in files.items()}, "loss_history": info["loss_history"]}
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    data_mod.plot_joint_distribution(ws.q, ws.p, out_dir / "train_joint_distribution.png",
                                     "seed-net training labels (uniform workspace, consistent branch)")
    for k, v in files.items():
        log(f"[ik-seed] wrote {v}")
    return metrics


def load_model(path: Path) -> IkSeedNet:
    blob = torch.load(path, map_location="cpu", weights_only=False)
    m = IkSeedNet(TSAI7, blob["stages"], blob["hidden"])
    m.load_state_dict(blob["state_dict"])
    return m.eval()
