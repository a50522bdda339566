"""The ``ctxnav`` command line: every pipeline stage is one command (SPEC §11)."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer
from rich.console import Console
from rich.table import Table

app = typer.Typer(help="Context-based, self-adaptive navigation of ground mobile robots.",
                  no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False)
scenario_app = typer.Typer(help="Generate and draw scenarios.", no_args_is_help=True)
app.add_typer(scenario_app, name="scenario")

console = Console()
err_console = Console(stderr=True)
F = TypeVar("F", bound=Callable[..., Any])


def user_errors(fn: F) -> F:
    """Turn a subsystem error into one red line on stderr and exit code 2 (no traceback)."""

    @wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from ctxnav.errors import user_error_types

        try:
            return fn(*args, **kwargs)
        except user_error_types() as err:
            err_console.print(f"[bold red]error:[/] {err}", highlight=False, soft_wrap=True)
            raise typer.Exit(2) from None

    return wrapper  # type: ignore[return-value]


@scenario_app.command("corridor")
@user_errors
def scenario_corridor(
    width: Annotated[float, typer.Option("--width", help="corridor width w in metres (paper: 4, 3, 2)")],
    clutter: Annotated[float, typer.Option("--clutter", help="C: square metres per obstacle (paper: 8, 4)")],
    out: Annotated[Path, typer.Option("--out", help="output directory")],
    seed: Annotated[int, typer.Option("--seed", help="instance seed (obstacles are drawn from it at run time)")] = 0,
) -> None:
    """Write the paper's training corridor: 21 m of shelves, int(w·21/C) obstacles."""
    from ctxnav.world.corridor import write_corridor
    from ctxnav.world.errors import ScenarioError

    if width <= 0.6 or clutter <= 0:
        raise ScenarioError(f"--width must be > 0.6 m and --clutter > 0, got {width} and {clutter}")
    path = write_corridor(out, width, clutter, instance=seed)
    console.print(f"wrote [bold]{path}[/] (+ map.yaml, map.pgm)")


@scenario_app.command("store")
@user_errors
def scenario_store(
    mission: Annotated[int, typer.Option("--mission", min=1, max=3, help="1: Area1, 2: Area2, 3: both")],
    out: Annotated[Path, typer.Option("--out", help="output directory")],
    seed: Annotated[int, typer.Option("--seed", help="kept for symmetry; obstacles are drawn at run time")] = 0,
) -> None:
    """Write a store mission of the synthetic supermarket."""
    from ctxnav.world.store import write_store

    path = write_store(out, mission)
    console.print(f"wrote [bold]{path}[/] (+ map.yaml, map.pgm)")


@scenario_app.command("show")
@user_errors
def scenario_show(
    scenario: Annotated[Path, typer.Argument(help="scenario YAML")],
    out: Annotated[Path, typer.Option("--out", help="PNG to write")],
    seed: Annotated[int, typer.Option("--seed", help="seed of the obstacle draw to show")] = 0,
) -> None:
    """Draw map, spawn areas, obstacles (drawn from --seed), start and goal."""
    import numpy as np

    from ctxnav.world.plot import save_scenario_figure
    from ctxnav.world.scenario import load_scenario

    sc = load_scenario(scenario)
    layout_rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[0])
    obstacles = sc.spawn_obstacles(layout_rng)
    save_scenario_figure(sc, out, obstacles, title=f"{sc.name} (seed {seed})")
    console.print(f"wrote [bold]{out}[/] ({len(obstacles)} obstacles)")


@app.command("bench")
@user_errors
def bench(
    names: Annotated[list[str] | None, typer.Argument(help="sim, dwa, teb, costmap, reason, loop")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="one JSON object per line per figure")] = False,
    quick: Annotated[bool, typer.Option("--quick", help="fewer repetitions")] = False,
) -> None:
    """Run speed benchmarks (medians, with ratios against a baseline measured in the same run)."""
    from ctxnav.benchrunner import available_benchmarks, run_benchmark

    known = available_benchmarks()
    chosen = names or list(known)
    for name in chosen:
        if name not in known:
            err_console.print(f"[bold red]error:[/] unknown benchmark {name!r} (known: {', '.join(known)})")
            raise typer.Exit(2)
    table = Table("benchmark", "value", "unit", "baseline", "ratio")
    for name in chosen:
        for fig in run_benchmark(known[name], quick=quick):
            if as_json:
                sys.stdout.write(json.dumps(fig) + "\n")
                sys.stdout.flush()
            else:
                table.add_row(fig["benchmark"], f"{fig['value']:.4g}", fig["unit"],
                              str(fig.get("baseline", "")), str(fig.get("ratio", "")))
    if not as_json:
        console.print(table)


def main() -> None:
    """Run the command line."""
    app()


if __name__ == "__main__":
    main()
