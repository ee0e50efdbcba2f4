"""`armloop ik-seed`: regenerate the uniform-workspace data, train the IK seed
network, quantise it and export firmware/models/tsai7_ik_{f32,s8}.h (+ vectors).
See docs/ik.md, "Seed network"."""

from __future__ import annotations

import shlex
from pathlib import Path
from typing import Optional

import typer


def register(app: typer.Typer) -> None:
    @app.command("ik-seed")
    def ik_seed(
        out: Path = typer.Option(..., "--out", help="run directory: seed_model.pt, metrics.json, plots"),
        header_dir: Optional[Path] = typer.Option(None, "--header-dir",
                                                  help="where the headers go (default firmware/models)"),
        n_train: int = typer.Option(60_000, help="uniform targets drawn for training"),
        n_eval: int = typer.Option(20_000, help="held-out uniform targets (accuracy in the banner)"),
        data_seed: int = typer.Option(1, help="data seed (held-out set uses data_seed + 1)"),
        hidden: str = typer.Option("64,64,64", help="hidden widths, comma separated"),
        stages: str = typer.Option("1-6", help="joints (1-based) per stage: '1-6' = one MLP; "
                                               "'1-3;4-6' = a 2-stage HNN; q7 is never predicted"),
        epochs: int = typer.Option(60, help="training epochs"),
        lr: float = typer.Option(3e-3, help="Adam peak learning rate (one-cycle schedule)"),
        fk_weight: float = typer.Option(3.0, help="weight of the distance term |FK(q) - p| / 1 cm"),
        seed: int = typer.Option(0, help="torch seed"),
    ) -> None:
        """Data -> train -> int8 -> C headers of the IK seed network (deterministic, one thread)."""
        from armloop.ik import seed_pipeline
        from armloop.ik.seednet import SeedTrainConfig

        try:
            widths = tuple(int(h) for h in hidden.split(",") if h.strip())
            groups = tuple(_parse_stage(s) for s in stages.split(";") if s.strip())
        except ValueError as e:
            typer.echo(f"[armloop] ik-seed: bad --hidden/--stages ({e})", err=True)
            raise typer.Exit(2)
        if not widths or not groups or min(n_train, n_eval, epochs) <= 0:
            typer.echo("[armloop] ik-seed: --hidden, --stages, --n-train, --n-eval, --epochs must be non-empty / "
                       "positive", err=True)
            raise typer.Exit(2)
        cfg = seed_pipeline.SeedRunConfig(
            n_train=n_train, n_eval=n_eval, data_seed=data_seed,
            train=SeedTrainConfig(hidden=widths, stages=groups, epochs=epochs, lr=lr, fk_weight=fk_weight,
                                  seed=seed))
        argv = ["armloop", "ik-seed", "--out", "RUN_DIR", "--n-train", str(n_train), "--n-eval", str(n_eval),
                "--data-seed", str(data_seed), "--hidden", hidden, "--stages", stages, "--epochs", str(epochs),
                "--lr", repr(lr), "--fk-weight", repr(fk_weight), "--seed", str(seed)]
        if header_dir is not None:
            argv += ["--header-dir", str(header_dir)]
        try:
            seed_pipeline.run(out, header_dir or seed_pipeline.DEFAULT_HEADER_DIR, cfg,
                              command=shlex.join(argv), log=typer.echo)
        except ValueError as e:
            typer.echo(f"[armloop] ik-seed: {e}", err=True)
            raise typer.Exit(1)


def _parse_stage(text: str) -> tuple:
    joints: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if "-" in part:
            a, b = (int(v) for v in part.split("-"))
            joints += list(range(a, b + 1))
        else:
            joints.append(int(part))
    if any(j < 1 or j > 6 for j in joints):
        raise ValueError(f"stage joints must be in 1..6 (q7 does not move the end point): {text!r}")
    return tuple(j - 1 for j in joints)
