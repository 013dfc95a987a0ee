"""`shuttle-hil fit-motor`: the IPMSM parameter fit (Eq. 10-16) against the paper's statements."""

from __future__ import annotations

import argparse

from hil.cli import options
from hil.cli.main import EXIT_OK


def register(sub) -> None:
    p = options.command(sub, "fit-motor", run, "the IPMSM parameter fit and its report", "fit-motor")
    options.add_json(p)


def run(args: argparse.Namespace) -> int:
    from plant import motor_fit
    from plant.params import DEFAULT

    shipped, refit = motor_fit.evaluate(DEFAULT.motor), motor_fit.fit(DEFAULT.motor)
    if args.json:
        options.print_json({"shipped": shipped.as_json(), "refit": refit.as_json()}, "fit-motor")
        return EXIT_OK
    print("shipped parameters (plant/params.py):")
    print("\n".join(shipped.lines()[1:]))
    print("\nrefit from them:")
    print("\n".join(refit.lines()))
    return EXIT_OK
