"""Variants of reactive QP + clearance on the scene families of ``bench_families.py``.

Issue 20 asks reactive QP + clearance to solve >= 95 % of the planner-feasible scenes of every family.
This script measures whether a setting gets there: each scene of a seed is generated and planned once
(``bench_families.generate`` and ``plan_of``), and every variant runs on its planner-feasible scenes
(``experiments.avoidance.run_scene``, scored by ``bench_families.score``: nothing entered, the tool
within 5 mm of the path, no limit exceeded).

A variant is ``label=key:value,key:value``. Its keys are ``[controller]`` keys (``k1``, ``xi``,
``d_i``, ``d_s``, ...; validated like an experiment file) or two settings of the clearance objective
that the config does not expose, tried here only:

* ``beta``: ``Clearance``'s sharpness (1/m; the shipped 50);
* ``lead``: the clearance objective sees moving obstacles ``lead`` s ahead of the present (the
  dampers and the predictive rows keep their own times).

Seed 1 is the one the shipped settings were tuned on, seed 2 is held out; report both.

Usage::

    python benchmarks/sweep_families.py --seed 1 --json benchmarks/families_sweep_seed1.json
    python benchmarks/sweep_families.py --seed 2 --variants "base=,xi 2=xi:2" --families crossing
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import baxter_redundancy.control as control
import bench_families as B
from baxter_redundancy._io import atomic_write_text
from baxter_redundancy.control import Clearance
from baxter_redundancy.experiments import avoidance as A
from baxter_redundancy.robots import baxter
from bench_avoidance import machine

DEFAULT_VARIANTS = (
    "base=",
    "k1 60=k1:60",
    "k1 100=k1:100",
    "xi 1.5=xi:1.5",
    "xi 2=xi:2",
    "xi 3=xi:3",
    "d_i 0.4=d_i:0.4",
    "beta 20=beta:20",
    "beta 100=beta:100",
    "lead 0.5 s=lead:0.5",
    "lead 1 s=lead:1",
    "lead 1.5 s=lead:1.5",
    "xi 2, lead 1 s=xi:2,lead:1",
)
OBJECTIVE_KEYS = ("beta", "lead")


def parse(variant: str) -> tuple[str, dict[str, Any], dict[str, float]]:
    """``label=key:value,...`` as (label, the [controller] keys, the objective's settings)."""
    label, _, rest = variant.partition("=")
    ctl: dict[str, Any] = dict(B.METHODS["qp-clearance"][1])
    obj: dict[str, float] = {}
    for item in filter(None, rest.split(",")):
        key, _, value = item.partition(":")
        (obj if key in OBJECTIVE_KEYS else ctl)[key] = float(value)
    return label.strip(), ctl, obj


@contextlib.contextmanager
def clearance_with(beta: float | None, lead: float) -> Iterator[None]:
    """``control.Clearance`` (what ``build_controller`` builds) with another sharpness or a lead time."""

    class Variant(Clearance):
        def __init__(self, proximity: Any, beta_: float = 50.0, kinds: Any = None) -> None:
            self.lead = lead
            super().__init__(proximity, beta=beta if beta is not None else beta_, kinds=kinds)

        def observe(self, t: float, other: Any = None) -> None:
            super().observe(t + self.lead, other)

    saved = control.Clearance
    control.Clearance = Variant  # type: ignore[misc]
    try:
        yield
    finally:
        control.Clearance = saved  # type: ignore[misc]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=B.TUNING_SEED)
    ap.add_argument("--scenes", type=int, default=20, help="per family")
    ap.add_argument("--families", default=",".join(B.FAMILIES))
    ap.add_argument(
        "--variants", default=";".join(DEFAULT_VARIANTS), help="';'-separated label=key:value,..."
    )
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    fams = [f for f in args.families.split(",") if f]
    if any(f not in B.FAMILIES for f in fams):
        ap.error(f"families are {B.FAMILIES}")
    variants = [parse(v) for v in args.variants.split(";") if v]
    cfgs = {label: B.validate({"controller": ctl}) for label, ctl, _ in variants}
    arm = baxter.left_arm()
    plan_cfg = B.config("plan+track")
    out: dict[str, Any] = {
        "machine": machine(),
        "seed": args.seed,
        "role": "tuning" if args.seed == B.TUNING_SEED else "held-out",
        "robot": "baxter left",
        "variants": {label: {"controller": ctl, "clearance": obj} for label, ctl, obj in variants},
        "load_average_start": os.getloadavg()[0],
        "families": {},
    }
    t0 = time.perf_counter()
    for fam in fams:
        rec: dict[str, Any] = {"feasible": [], "success": {label: [] for label, _, _ in variants}}
        out["families"][fam] = rec
        for i in range(args.scenes):
            try:
                s = B.generate(arm, fam, i, args.seed)
            except RuntimeError:
                continue
            plan, _ = B.plan_of(arm, s, plan_cfg)
            if not plan.feasible:
                continue
            rec["feasible"].append(i)
            for label, _, obj in variants:
                outcomes: list[int] = []
                with clearance_with(obj.get("beta"), obj.get("lead", 0.0)):
                    run = A.run_scene(arm, s, B._factory(cfgs[label], s.scene, None, outcomes))
                if B.score(arm, s, run, outcomes)["success_all"]:
                    rec["success"][label].append(i)
        print(f"{fam}: {len(rec['feasible'])} feasible; "
              + ", ".join(f"{lb} {len(v)}" for lb, v in rec["success"].items()), flush=True)  # fmt: skip
    out["load_average_end"] = os.getloadavg()[0]
    out["wall_s"] = time.perf_counter() - t0
    total = sum(len(r["feasible"]) for r in out["families"].values())
    print(f"seed {args.seed}, {total} feasible scenes:")
    for label, _, _ in variants:
        per = [f"{len(r['success'][label])}/{len(r['feasible'])}" for r in out["families"].values()]
        ok = sum(len(r["success"][label]) for r in out["families"].values())
        print(f"  {label:16s} {ok:3d}/{total} ({100 * ok / max(total, 1):.0f} %)  per family {' '.join(per)}")
    if args.json:
        atomic_write_text(args.json, json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
