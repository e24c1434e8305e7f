"""TOML text of plain tables (tomllib reads TOML; the standard library does not write it)."""

import json
import math

from ..errors import InputError


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise InputError(f"cannot write {v!r} to TOML")


def dumps_toml(tables: dict, header: str = "") -> str:
    """TOML text of {section: {key: scalar | list | {subtable}}} or {section: [tables]}."""
    lines = [f"# {header}", ""] if header else []

    def table(name, body):
        sub = {k: v for k, v in body.items() if isinstance(v, dict)}
        lines.append(f"[{name}]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in body.items() if not isinstance(v, dict))
        lines.append("")
        for k, v in sub.items():
            table(f"{name}.{k}", v)

    for name, body in tables.items():
        if isinstance(body, list):
            for item in body:
                lines.append(f"[[{name}]]")
                lines.extend(f"{k} = {_toml_value(v)}" for k, v in item.items())
                lines.append("")
        else:
            table(name, body)
    return "\n".join(lines)
