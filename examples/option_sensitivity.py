"""Which contact-model option (docs/model.md#options) moves an impact's outcome: one point, run once per option.

    python examples/option_sensitivity.py --agglomerate runs/fam5000/gamma_0.02.h5 --velocity 1
        [--output runs/options] [--threads 1]

The same prepared agglomerate is impacted with the default options and with each
alternative of docs/model.md#options (its bonds and history are kept; only the contact law changes
from the impact on). Finished runs are reused, so the script can be stopped and rerun.
"""

import argparse
import dataclasses
from pathlib import Path

import agglodem
from agglodem.physics.contact.model import ContactOptions

VARIANTS = {
    "default": {},
    "slide_during_peeling": {"slide_during_peeling": True},
    "bond_break_max_tension": {"bond_break": "max_tension"},
    "normal_damping_hertz": {"normal_damping_stiffness": "hertz"},
}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agglomerate", required=True)
    parser.add_argument("--velocity", type=float, required=True)
    parser.add_argument("--output", default="runs/options")
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--variants", nargs="*", default=list(VARIANTS))
    args = parser.parse_args()
    base = agglodem.load_agglomerate(args.agglomerate)
    print("variant | regime | fragments | largest | broken-off | damage ratio | bond breaks | COR")
    for name in args.variants:
        agg = dataclasses.replace(base, options=ContactOptions(**VARIANTS[name]))
        out = Path(args.output) / f"g{base.surface_energy:g}_v{args.velocity:g}_{name}"
        s = agglodem.impact(agg, args.velocity, output=out, resume=True, threads=args.threads).summary
        cor = s["coefficient_of_restitution"]
        print(f"{name} | {s['regime']} | {s['n_fragments']} | {s['largest_fragment_size']} | "
              f"{s['broken_off_fraction']:.3f} | {s['damage_ratio']:.3f} | {s['bond_break_events']} | "
              f"{'-' if cor is None else f'{cor:.3f}'}", flush=True)


if __name__ == "__main__":
    main()
