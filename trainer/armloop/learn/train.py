"""Training the recurrent inverse-dynamics networks (Patel et al., section 4).

What is the paper's:
  * the network (armloop.learn.models), z-score inputs;
  * Adam, initial learning rate 0.005, L2 regularisation 0.0005, 500 epochs
    (the `full` config), MSE loss (here on z-scored torque; MATLAB's
    regressionLayer has no output normalisation, which only rescales the
    loss per joint).
  * L2: MATLAB adds lambda/2 |w|^2 to the loss, i.e. lambda w to the gradient
    before the Adam moments, which is exactly torch.optim.Adam's
    weight_decay (coupled L2, not AdamW's decoupled decay). Its
    sequence-to-sequence half-MSE, 1/(2S) sum over time and responses, is
    our mean over time and the two joints, so lambda = 0.0005 weighs the same
    against the data term. MATLAB's BiasL2Factor defaults to 0, so biases are
    not decayed here either.

What is decided here, and why:
  * The rate. The network is trained at the loop rate: one recurrent step per
    sample of the data set, whose dt is the firmware's tick (1 ms). The paper
    trains at 3 ms and runs the network at 1 ms. A feed-forward map
    tau = f(q, dq, qdd) would not care, but a recurrent network's state is a
    discrete-time dynamical system, h_k+1 = phi(h_k, x_k): every time constant
    its gates have learned is counted in steps. Run at 1 ms a network trained
    at 3 ms sees the world three times slower than it learned it: its memory
    lasts a third as long in seconds, and the inputs change a third as much
    per step as it was trained to expect. Training on the tick keeps the
    state's dynamics the ones it will run with. The model records the dt it
    was trained at (meta["dt"]); anything that deploys it should check it.
  * Samples: windows of `window` steps cut at random offsets from the training
    trajectories, each from the zero state, because the firmware resets the
    network's state on every mode change and starts tracking from it; so the
    first steps after a reset are trained, not just the steady state. An epoch
    is as many windows as it takes to draw every training sample once on
    average (ceil(samples / window)).
  * Validation: the last `val_fraction` of every TRAINING trajectory is held
    out and streamed from the zero state after each epoch; the test split is
    only for the final evaluation (armloop.learn.evaluate).
  * Reproducibility: the seed fixes the initial weights, and every epoch's
    windows and dropout masks are drawn from generators seeded by (seed,
    epoch), so a run resumed from a checkpoint continues exactly as the
    uninterrupted run would have; torch.use_deterministic_algorithms, a fixed
    CPU thread count (the reduction order of a matmul may depend on it).
  * Threads: 1 by default. On this 2-core machine, shared with other work,
    two torch threads ran 5-15x slower than one (each op waits for the
    thread that got descheduled); two pay only on an idle machine.

Outputs in OUT/: checkpoints/epoch_XXXX.pt every `checkpoint_every` epochs and
at the last, best.pt (best validation loss), model.pt (final weights),
train_log.json (config, per-epoch loss/val/throughput, test metrics),
evaluation.json (streamed test-split evaluation of model.pt and best.pt).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import numpy as np
import torch
from torch import nn

from armloop.learn import models as models_mod

LOOP_DT_S = 0.001  # the firmware's tick


@dataclass(frozen=True)
class TrainConfig:
    name: str
    epochs: int
    window: int = 256              # steps per training sequence
    batch_size: int = 32           # sequences per mini-batch
    lr: float = 0.005              # Adam, initial
    weight_decay: float = 0.0005   # L2 (coupled, weights only)
    lr_drop_period: int = 0        # epochs; 0 = constant rate (MATLAB 'piecewise' otherwise)
    lr_drop_factor: float = 0.1
    grad_clip: Optional[float] = None  # max global gradient norm; None = off (MATLAB's default)
    val_fraction: float = 0.1      # tail of every training trajectory held out
    checkpoint_every: int = 10     # epochs


# Sizes below: 27 x 10 s training trajectories at 1 ms = 243,000 training samples per
# epoch after the 10 % validation tails. Measured here (2-core VM shared with other
# work, 1 thread): LSTM 35-44k samples/s, GRU 22-37k (the same shapes with 2 threads:
# 50-56k when the machine is idle, 1-3k when it is not).
CONFIGS: dict[str, TrainConfig] = {
    # The paper: 500 epochs at 0.005 / 0.0005; batch and schedule are not given
    # (MATLAB's default would be a constant rate). 121.5M samples: ~50 min per
    # LSTM on 1 thread, ~37 min on 2 idle threads, longer for the GRU.
    "full": TrainConfig("full", epochs=500, window=256, batch_size=32, checkpoint_every=25),
    # What 2 CPU cores afford for the shipped models: 12.2M samples, measured 7.4 min
    # (GRU) and 11.3 min (LSTM, under heavier load; ~6 min at 35k samples/s). Larger
    # batches, a rate drop for the last 15 epochs, gradient-norm clipping.
    "ship": TrainConfig("ship", epochs=50, window=256, batch_size=64, lr_drop_period=35,
                        lr_drop_factor=0.2, grad_clip=1.0, checkpoint_every=5),
    # For tests: short windows, small batches, a few epochs (seconds on small data).
    "fast": TrainConfig("fast", epochs=8, window=128, batch_size=16, lr_drop_period=6,
                        lr_drop_factor=0.2, grad_clip=1.0, checkpoint_every=2),
}


@dataclass
class TrainResult:
    model: models_mod.InverseDynamicsRNN
    out_dir: Path
    history: list[dict]
    best_epoch: int
    metrics: Optional[dict]      # evaluation of model.pt on the test split (None without one)
    log: dict


def get_config(name: str, **overrides: Any) -> TrainConfig:
    if name not in CONFIGS:
        raise ValueError(f"unknown config {name!r}; one of {sorted(CONFIGS)}")
    overrides = {k: v for k, v in overrides.items() if v is not None}
    return dataclasses.replace(CONFIGS[name], **overrides)


def load_dataset(path: Path):
    from armloop.learn.dataset import load_dataset as load

    return load(Path(path))


def resolve_device(device: str) -> torch.device:
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if device == "cuda" and not torch.cuda.is_available():
        raise RuntimeError("--device cuda: no CUDA device is available")
    if device not in ("cpu", "cuda"):
        raise ValueError(f"device must be auto, cpu or cuda, got {device!r}")
    return torch.device(device)


def set_determinism(seed: int, device: torch.device, threads: int) -> None:
    if device.type == "cuda":
        os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
        torch.backends.cudnn.deterministic = True
        torch.backends.cudnn.benchmark = False
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True, warn_only=True)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)


def _epoch_seed(seed: int, epoch: int) -> int:
    return (seed * 1_000_003 + epoch) % 2**63


class _WindowSampler:
    """Training windows from the head of each training trajectory, validation tails."""

    def __init__(self, trajectories, model: models_mod.InverseDynamicsRNN, window: int,
                 val_fraction: float, device: torch.device) -> None:
        train_x, train_y, self.val = [], [], []
        for tr in trajectories:
            x, y = np.asarray(tr.features(), np.float64), np.asarray(tr.targets(), np.float64)
            n_val = int(round(len(x) * val_fraction)) if val_fraction > 0 else 0
            n_train = len(x) - n_val
            train_x.append(x[:n_train])
            train_y.append(y[:n_train])
            if n_val > 0:
                self.val.append((tr.name, x[n_train:], y[n_train:]))
        self.train_samples = sum(len(x) for x in train_x)
        if self.train_samples == 0:
            raise ValueError("the data set has no training samples")
        model.fit_normalisation(np.concatenate(train_x), np.concatenate(train_y))
        usable = [i for i, x in enumerate(train_x) if len(x) >= window]
        if not usable:
            raise ValueError(f"no training trajectory has {window} samples (the window); "
                             f"longest: {max(len(x) for x in train_x)}")
        self.window = window
        # Normalised with the model's own float32 buffers, so training sees what forward() computes.
        with torch.no_grad():
            xs = [model.normalise_input(torch.as_tensor(x, dtype=torch.float32)) for x in train_x]
            ys = [model.normalise_output(torch.as_tensor(y, dtype=torch.float32)) for y in train_y]
        self.x = torch.cat(xs).to(device)
        self.y = torch.cat(ys).to(device)
        starts, base = [], 0
        for i, x in enumerate(train_x):
            if i in usable:
                starts.append(np.arange(base, base + len(x) - window + 1))
            base += len(x)
        self.starts = np.concatenate(starts)
        self.offsets = torch.arange(window, device=device)
        self.device = device

    def windows_per_epoch(self) -> int:
        return math.ceil(self.train_samples / self.window)

    def epoch_batches(self, rng: np.random.Generator, batch_size: int):
        n = self.windows_per_epoch()
        chosen = self.starts[rng.integers(0, self.starts.size, size=n)]
        for i in range(0, n, batch_size):
            idx = torch.as_tensor(chosen[i:i + batch_size], device=self.device)[:, None] + self.offsets
            yield self.x[idx], self.y[idx]


def validate(model: models_mod.InverseDynamicsRNN, val, device: torch.device) -> Optional[dict]:
    """Streams each held-out tail from the zero state (eval mode): normalised MSE over all
    samples, and RMSE per joint in N m."""
    if not val:
        return None
    model.eval()
    sse_norm, sse = 0.0, np.zeros(2)
    n = 0
    with torch.inference_mode():
        for _, x, y in val:
            xt = torch.as_tensor(x, dtype=torch.float32, device=device)[None]
            yt = torch.as_tensor(y, dtype=torch.float32, device=device)[None]
            tau, _ = model(xt)
            sse_norm += float(((model.normalise_output(tau) - model.normalise_output(yt)) ** 2).sum())
            sse += ((tau - yt) ** 2).sum(dim=(0, 1)).double().cpu().numpy()
            n += len(x)
    model.train()
    return {"loss": sse_norm / (n * 2), "rmse_nm": np.sqrt(sse / n).tolist()}


def _optimizer(model: nn.Module, cfg: TrainConfig) -> torch.optim.Optimizer:
    decay = [p for name, p in model.named_parameters() if not name.split(".")[-1].startswith("bias")]
    no_decay = [p for name, p in model.named_parameters() if name.split(".")[-1].startswith("bias")]
    return torch.optim.Adam([{"params": decay, "weight_decay": cfg.weight_decay},
                             {"params": no_decay, "weight_decay": 0.0}], lr=cfg.lr)


def _lr_at(cfg: TrainConfig, epoch: int) -> float:
    if cfg.lr_drop_period <= 0:
        return cfg.lr
    return cfg.lr * cfg.lr_drop_factor ** ((epoch - 1) // cfg.lr_drop_period)


def _write_json(path: Path, obj: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2) + "\n")
    tmp.replace(path)


def train(dataset, cell: str, config: TrainConfig | str, out_dir: Path, seed: int = 0,
          epochs: Optional[int] = None, device: str = "auto", resume: Optional[Path] = None,
          threads: int = 1, quiet: bool = False, evaluate_test: bool = True,
          console=None) -> TrainResult:
    """Trains one network. `dataset`: a directory or an object with .meta, .train, .test."""
    if isinstance(dataset, (str, Path)):
        dataset = load_dataset(Path(dataset))
    # Determinism and the thread count are process-wide; put them back afterwards.
    saved = (torch.get_num_threads(), torch.are_deterministic_algorithms_enabled(),
             torch.is_deterministic_algorithms_warn_only_enabled())
    try:
        return _train(dataset, cell, config, out_dir, seed, epochs, device, resume, threads, quiet,
                      evaluate_test, console)
    finally:
        torch.set_num_threads(saved[0])
        torch.use_deterministic_algorithms(saved[1], warn_only=saved[2])


def _train(dataset, cell, config, out_dir, seed, epochs, device, resume, threads, quiet, evaluate_test,
           console) -> TrainResult:
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from armloop.console import report_console
    from armloop.learn.evaluate import evaluate, summary

    cfg = get_config(config) if isinstance(config, str) else config
    if epochs is not None:
        cfg = dataclasses.replace(cfg, epochs=epochs)
    out_dir = Path(out_dir)
    (out_dir / "checkpoints").mkdir(parents=True, exist_ok=True)
    dev = resolve_device(device)
    set_determinism(seed, dev, threads)
    console = console or report_console()

    meta_ds = dict(dataset.meta)
    dt = float(meta_ds.get("dt", LOOP_DT_S))
    if abs(dt - LOOP_DT_S) > 1e-12 and not quiet:
        console.print(f"[yellow]warning: the data set's dt is {dt} s, not the loop's {LOOP_DT_S} s; "
                      "the network's state dynamics will be those of its training rate[/]")

    model = models_mod.InverseDynamicsRNN(cell)  # initial weights from torch.manual_seed(seed)
    sampler = _WindowSampler(dataset.train, model, cfg.window, cfg.val_fraction, dev)
    model.to(dev)
    opt = _optimizer(model, cfg)

    history: list[dict] = []
    best = {"epoch": 0, "loss": math.inf}
    start_epoch = 1
    if resume is not None:
        ck = torch.load(Path(resume), map_location=dev, weights_only=True)
        training = ck.get("training")
        if training is None:
            raise ValueError(f"{resume}: a model file, not a training checkpoint")
        if ck["cell"] != cell:
            raise ValueError(f"{resume}: checkpoint is a {ck['cell']} network, asked for {cell}")
        if training["seed"] != seed:
            raise ValueError(f"{resume}: checkpoint was trained with seed {training['seed']}, asked for {seed}")
        ck_sha = ck["meta"].get("dataset_sha256")
        if ck_sha and meta_ds.get("dataset_sha256") and ck_sha != meta_ds["dataset_sha256"]:
            raise ValueError(f"{resume}: checkpoint was trained on data set {ck_sha[:12]}, this is "
                             f"{meta_ds['dataset_sha256'][:12]}")
        ck_cfg = {k: v for k, v in ck["meta"].get("config", {}).items() if k != "epochs"}
        our_cfg = {k: v for k, v in dataclasses.asdict(cfg).items() if k != "epochs"}
        if ck_cfg and ck_cfg != our_cfg:
            diff = sorted(k for k in our_cfg if ck_cfg.get(k) != our_cfg[k])
            raise ValueError(f"{resume}: checkpoint was trained with another config ({', '.join(diff)} differ); "
                             "only --epochs may change on resume")
        model.load_state_dict(ck["state_dict"])
        opt.load_state_dict(training["optimizer"])
        history = list(training["history"])
        best = dict(training["best"])
        start_epoch = int(training["epoch"]) + 1

    base_meta = {
        "config": dataclasses.asdict(cfg), "seed": seed, "dt": dt,
        "dataset_sha256": meta_ds.get("dataset_sha256"), "dataset_source": meta_ds.get("source"),
        "features": meta_ds.get("features"), "targets": meta_ds.get("targets"),
        "train_trajectories": [tr.name for tr in dataset.train], "device": dev.type, "threads": threads,
        "git_commit": models_mod.git_commit(),
    }

    def checkpoint(path: Path, epoch: int) -> None:
        payload = models_mod.model_payload(model, {**base_meta, "epoch": epoch})
        payload["training"] = {"epoch": epoch, "seed": seed, "optimizer": opt.state_dict(),
                               "history": history, "best": best}
        tmp = path.with_name(path.name + ".tmp")
        torch.save(payload, tmp)
        tmp.replace(path)

    def write_log(extra: Optional[dict] = None) -> dict:
        log = {**base_meta, "cell": cell, "train_samples": sampler.train_samples,
               "val_samples": sum(len(x) for _, x, _ in sampler.val), "windows_per_epoch": sampler.windows_per_epoch(),
               "epochs": history, "best_epoch": best["epoch"], "best_val_loss": best["loss"],
               "seconds": sum(h["seconds"] for h in history), **(extra or {})}
        _write_json(out_dir / "train_log.json", log)
        return log

    batches_per_epoch = math.ceil(sampler.windows_per_epoch() / cfg.batch_size)
    progress = Progress(TextColumn("{task.description}"), BarColumn(),
                        TextColumn("loss {task.fields[loss]:.4f}  val {task.fields[val]:.4f}  "
                                   "{task.fields[sps]:,.0f} samples/s"),
                        TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                        console=console, disable=quiet, transient=False)
    if not quiet:
        console.print(f"[bold]train[/] {cell} config {cfg.name}: {cfg.epochs} epochs x {batches_per_epoch} "
                      f"batches of {cfg.batch_size} x {cfg.window} steps, {sampler.train_samples:,} training "
                      f"samples ({len(sampler.val)} validation tails), device {dev.type}, {threads} threads, "
                      f"seed {seed}")
    model.train()
    with progress:
        task = progress.add_task(f"epoch {start_epoch}/{cfg.epochs}",
                                 total=max(cfg.epochs, start_epoch - 1) * batches_per_epoch,
                                 completed=(start_epoch - 1) * batches_per_epoch,
                                 loss=history[-1]["loss"] if history else math.nan,
                                 val=(history[-1]["val_loss"] or math.nan) if history else math.nan, sps=0.0)
        for epoch in range(start_epoch, cfg.epochs + 1):
            lr = _lr_at(cfg, epoch)
            for group in opt.param_groups:
                group["lr"] = lr
            rng = np.random.default_rng(_epoch_seed(seed, epoch))
            torch.manual_seed(_epoch_seed(seed, epoch))  # dropout masks
            t0 = time.perf_counter()
            loss_sum, n_batches, samples = 0.0, 0, 0
            for x, y in sampler.epoch_batches(rng, cfg.batch_size):
                opt.zero_grad(set_to_none=True)
                pred, _ = model.forward_normalised(x)
                loss = nn.functional.mse_loss(pred, y)
                loss.backward()
                if cfg.grad_clip is not None:
                    nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
                opt.step()
                loss_sum += float(loss.detach())
                n_batches += 1
                samples += x.shape[0] * x.shape[1]
                elapsed = time.perf_counter() - t0
                progress.update(task, advance=1, loss=loss_sum / n_batches, sps=samples / max(elapsed, 1e-9),
                                description=f"epoch {epoch}/{cfg.epochs}")
            train_seconds = time.perf_counter() - t0
            val = validate(model, sampler.val, dev)
            seconds = time.perf_counter() - t0
            record = {"epoch": epoch, "lr": lr, "loss": loss_sum / n_batches,
                      "val_loss": val["loss"] if val else None, "val_rmse_nm": val["rmse_nm"] if val else None,
                      "samples": samples, "train_seconds": train_seconds, "seconds": seconds,
                      "samples_per_s": samples / train_seconds}
            history.append(record)
            score = val["loss"] if val else record["loss"]
            if score < best["loss"]:
                best = {"epoch": epoch, "loss": score}
                models_mod.save_model(model, out_dir / "best.pt",
                                      {**base_meta, "epoch": epoch, "val_loss": record["val_loss"],
                                       "val_rmse_nm": record["val_rmse_nm"]})
            if epoch % cfg.checkpoint_every == 0 or epoch == cfg.epochs:
                checkpoint(out_dir / "checkpoints" / f"epoch_{epoch:04d}.pt", epoch)
            write_log()
            progress.update(task, val=val["loss"] if val else math.nan)
            if not quiet:
                val_txt = (f"val {val['loss']:.5f} (RMSE {val['rmse_nm'][0]:.3f}/{val['rmse_nm'][1]:.3f} N m)"
                           if val else "no validation")
                progress.console.print(f"epoch {epoch:4d}/{cfg.epochs} lr {lr:.1e} loss {record['loss']:.5f} "
                                       f"{val_txt} {record['samples_per_s']:,.0f} samples/s "
                                       f"{seconds:.1f} s{' *best' if best['epoch'] == epoch else ''}",
                                       highlight=False)

    final_meta = {**base_meta, "epoch": history[-1]["epoch"] if history else 0,
                  "val_loss": history[-1]["val_loss"] if history else None,
                  "best_epoch": best["epoch"]}
    metrics = None
    extra: dict = {}
    if evaluate_test and dataset.test:
        model.eval()
        evaluations = {"model.pt": evaluate(model, dataset.test, device=dev)}
        if (out_dir / "best.pt").exists():
            best_model, _ = models_mod.load_model(out_dir / "best.pt")
            evaluations["best.pt"] = evaluate(best_model.to(dev), dataset.test, device=dev)
        _write_json(out_dir / "evaluation.json", evaluations)
        metrics = evaluations["model.pt"]
        final_meta["metrics"] = summary(metrics)
        extra = {"test_metrics": {k: summary(v) for k, v in evaluations.items()}}
    models_mod.save_model(model, out_dir / "model.pt", final_meta)
    log = write_log(extra)
    model.eval()
    return TrainResult(model=model, out_dir=out_dir, history=history, best_epoch=best["epoch"],
                       metrics=metrics, log=log)
