"""The armloop command. Every user-facing job is a subcommand here."""

from __future__ import annotations

import os
import subprocess
import sys

import typer

from armloop import build as build_mod
from armloop import netns, paths

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="armloop: learned-model robot arm control. Firmware loop, ODE sim, trainer.",
)


@app.command()
def build(preset: str = typer.Option("release", help="CMake preset to build")) -> None:
    """Configure (once) and build the C++ tree."""
    build_mod.ensure_built(preset, quiet=False)


@app.command()
def test(
    pytest_args: list[str] = typer.Argument(None, help="extra arguments for pytest"),
    cpp: bool = typer.Option(True, help="run the C++ (ctest) suites"),
    python: bool = typer.Option(True, help="run the pytest suites"),
) -> None:
    """Build, then run every test (ctest + pytest) inside a private network namespace."""
    netns.reexec_in_private_netns()
    build_mod.ensure_built("release")
    failed = []
    if cpp:
        rc = subprocess.run(
            ["ctest", "--preset", "release", "-j", str(os.cpu_count() or 2)],
            cwd=paths.REPO_ROOT,
        ).returncode
        if rc != 0:
            failed.append("ctest")
    if python:
        rc = subprocess.run(
            [sys.executable, "-m", "pytest", "-ra", str(paths.REPO_ROOT / "tests" / "python"), *(pytest_args or [])],
            cwd=paths.REPO_ROOT,
        ).returncode
        if rc != 0:
            failed.append("pytest")
    if failed:
        typer.echo(f"[armloop] FAILED: {', '.join(failed)}", err=True)
        raise typer.Exit(1)
    typer.echo("[armloop] all tests passed")


def main() -> None:
    app()


if __name__ == "__main__":
    main()
