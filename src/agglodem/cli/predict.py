"""`agglodem predict --study DIR --velocity V --surface-energy G [--json]`."""

import json
from pathlib import Path

import click

from ._common import report_errors


@click.command("predict")
@click.option("--study", "study_dir", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Folder of a finished (or partly finished) `agglodem study`.")
@click.option("--velocity", "-V", type=float, required=True, help="Impact speed V [m/s].")
@click.option("--surface-energy", "-g", type=float, required=True, help="Surface energy gamma [J/m^2].")
@click.option("--json", "as_json", is_flag=True, help="Print the prediction as JSON.")
@report_errors
def command(study_dir, velocity, surface_energy, as_json):
    """Regime and damage ratio that a finished regime map predicts for a new (V, gamma)."""
    from ..io.atomic import to_jsonable
    from ..sweeps.predict import predict

    prediction = predict(study_dir, velocity, surface_energy)
    if as_json:
        click.echo(json.dumps(to_jsonable(prediction.to_dict()), indent=2))
    else:
        for line in prediction.lines():
            click.echo(line)
