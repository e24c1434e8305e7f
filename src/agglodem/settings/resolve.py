"""Settings given by name (a CLI call, a study file's table) turned into the API's objects."""

from __future__ import annotations

from dataclasses import replace

from ..errors import InputError
from .definitions import by_owner


def contact_model(values: dict, base=None):
    """The `ContactModel` that model settings `values` ({setting name: value}) describe.

    values["name"] picks a named set ("custom": the default slots); without it the model starts
    from `base` (default: the paper's, "thornton-yin"). The slots and options given change it;
    a model that then differs from where it started is recorded as "custom".
    """
    from ..physics.contact.model import ContactModel

    values = dict(values)
    name = values.pop("name", None)
    if name is not None:
        base = ContactModel() if name == "custom" else ContactModel.named(name)
    elif base is None:
        base = ContactModel.named("thornton-yin")
    option_names = {s.name for s in by_owner("ContactOptions")}
    slot_names = {s.name for s in by_owner("ContactModel")}
    unknown = sorted(set(values) - option_names - slot_names)
    if unknown:
        raise InputError(f"unknown contact model settings {unknown}")
    options = {k: values.pop(k) for k in list(values) if k in option_names}
    model = replace(base, **values, options=replace(base.options, **options))
    if model != base:
        model = replace(model, name="custom")
    return model


def model_values(model) -> dict:
    """{setting name: value} of a `ContactModel`: its name, slots and options, flat as in [model]."""
    d = model.to_dict()
    return {**{k: v for k, v in d.items() if k != "options"}, **d["options"]}


def material(values: dict, base=None):
    """A `Material`: `base` (default: paper Table 2) with the material and wall settings `values` changed."""
    from ..physics.materials import Material

    base = Material() if base is None else base
    return replace(base, **values) if values else base


__all__ = ["contact_model", "material", "model_values"]
