"""Command-line options generated from the frozen configuration dataclasses.

Each field becomes `--field-name` with its type, default and help text (`metadata["help"]`);
booleans become `--name / --no-name`, tuples take several values. `build` turns the parsed
arguments back into the dataclass, whose own validation then reports bad values.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import typing


def _option(name: str, prefix: str = "") -> str:
    return "--" + prefix + name.replace("_", "-")


def add_config_args(parser: argparse.ArgumentParser, cls, *, title: str | None = None,
                    defaults: dict | None = None, unset: bool = False,
                    prefix: str = "") -> None:
    """Add one option per field of dataclass `cls`; `defaults` overrides field defaults. A
    field that is itself a dataclass gets no option (add its class's own). With `unset`, an
    option not given parses as None, for `build` to take from a base config chosen later.
    `prefix` starts every option's name (`--f-lr`), for two classes with fields of one name."""
    group = parser.add_argument_group(title or cls.__name__, (cls.__doc__ or "").strip())
    hints = typing.get_type_hints(cls)
    defaults = defaults or {}
    for field in dataclasses.fields(cls):
        default = defaults.get(field.name, field.default)
        help_text = field.metadata.get("help", "")
        kind = hints[field.name]
        if dataclasses.is_dataclass(kind):
            continue
        kwargs: dict = {"dest": f"{cls.__name__}.{field.name}",
                        "default": None if unset else default}
        if kind is bool:
            group.add_argument(_option(field.name, prefix), action=argparse.BooleanOptionalAction,
                               help=f"{help_text} (default: {default})", **kwargs)
            continue
        if typing.get_origin(kind) is tuple:
            item = typing.get_args(kind)[0]
            kwargs.update(nargs="+", type=item, metavar=item.__name__.upper())
        else:
            kwargs.update(type=kind, metavar=kind.__name__.upper())
        if "choices" in field.metadata:
            kwargs["choices"] = field.metadata["choices"]
            kwargs.pop("metavar", None)
        shown = "inf" if isinstance(default, float) and math.isinf(default) else default
        group.add_argument(_option(field.name, prefix), help=f"{help_text} (default: {shown})",
                           **kwargs)


def build(cls, namespace: argparse.Namespace, base=None, **nested):
    """The dataclass `cls` from parsed arguments added by `add_config_args`: options parsed
    as None (`unset`) take `base`'s value, and dataclass fields come from `nested` (by
    default `base`'s, or the field's default)."""
    values = {}
    for field in dataclasses.fields(cls):
        if dataclasses.is_dataclass(typing.get_type_hints(cls)[field.name]):
            if field.name in nested:
                values[field.name] = nested[field.name]
            elif base is not None:
                values[field.name] = getattr(base, field.name)
            continue
        value = getattr(namespace, f"{cls.__name__}.{field.name}")
        if value is None and base is not None:
            value = getattr(base, field.name)
        values[field.name] = tuple(value) if isinstance(value, list) else value
    return cls(**values)
