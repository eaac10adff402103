"""`roll experiences`: the duration experiences generated from the structure of the kitchen's plans."""

from __future__ import annotations

from pathlib import Path

import typer

from .common import fail


def experiences_command(
    plans: list[str] = typer.Argument(None, help="plans to analyse: prepare_pasta, lay_the_table [default: both]",
                                      show_default=False, metavar="PLAN"),
    seed: int = typer.Option(7, help="the kitchen's seed for the run the structure is read from"),
    out: Path = typer.Option(None, help="write the specs to this .pl file instead of printing them",
                             show_default=False),
) -> None:
    """Prints the raw experiences of every sub-plan's duration, with their abstractions and learning problems.

    The plans run once in the kitchen and their sub-plans (tagged steps, routines, goals) are read from the
    run; each gets a duration experience, written as spec terms that `roll check` and `load_spec` take.
    """
    from roll_sim.interleaving import PLANS, experience_specs

    chosen = tuple(plans or PLANS)
    unknown = [plan for plan in chosen if plan not in PLANS]
    if unknown:
        raise fail("experiences", f"no plan {unknown[0]}: write one of {', '.join(PLANS)}")
    text = experience_specs(chosen, seed)
    if out is None:
        print(text, end="")
        return
    if out.suffix != ".pl":
        raise fail("experiences", f"{out}: a spec file ends in .pl; write --out {out.with_suffix('.pl')}")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(f"wrote {text.count('raw_experience(')} duration experiences to {out}")


def register(app: typer.Typer) -> None:
    """Adds this module's commands to the `roll` app."""
    app.command("experiences")(experiences_command)
