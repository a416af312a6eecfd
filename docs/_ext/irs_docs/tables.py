"""Markdown tables written from the code when the docs build.

The vehicle catalogue (:mod:`irs_gym.catalogue`), the similitude table
(:mod:`irs_gym.analysis.similitude_tables`), the registered controllers
(:mod:`baselines.policy`) and the benchmark protocol
(:mod:`train.evaluation.protocol`, :mod:`train.bench.config`). The protocol
tables are written from whatever those modules export (every dataclass
constant, every ``*_config()`` preset), so that they follow the code when it
changes.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

__all__ = [
    "catalogue_sources",
    "catalogue_table",
    "controllers_table",
    "descriptions_table",
    "markdown_table",
    "module_constants",
    "parameter_defaults",
    "preset_tables",
    "similitude_markdown",
]


def _cell(value: Any) -> str:
    text = str(value).replace("\n", " ")
    return text.replace("|", "\\|")


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """Return a Markdown pipe table (pipes in cells escaped)."""
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _g(value: float, digits: int = 4) -> str:
    return f"{value:.{digits}g}"


def _servo(servo: Any) -> str:
    if servo is None:
        return "none"
    hz = servo.natural_frequency / (2 * math.pi)
    return (
        f"{_g(servo.gain, 3)} rad/V, {_g(hz, 3)} Hz, zeta {_g(servo.damping, 3)}, "
        f"{_g(servo.rate_limit, 3)} rad/s, +-{_g(servo.command_limit, 3)} V"
    )


def catalogue_table() -> str:
    """Every catalogue car: chassis, servos, delay, design speed, body.

    Returns
    -------
    str
        A Markdown table, one row per :func:`irs_gym.catalogue.list_vehicles` name.
    """
    from irs_gym.catalogue import get_vehicle, list_vehicles

    header = [
        "name", "m [kg]", "Iz [kg m^2]", "a / b [m]", "Cf / Cr [N/rad]", "mu [-]",
        "front servo", "rear servo", "delay [ms]", "design speed [m/s]", "body l x w [m]",
    ]  # fmt: skip
    rows = []
    for name in list_vehicles():
        car = get_vehicle(name)
        c = car.chassis
        rows.append(
            [
                f"`{name}`",
                _g(c.mass),
                _g(c.yaw_inertia),
                f"{_g(c.cg_to_front)} / {_g(c.cg_to_rear)}",
                f"{_g(c.cornering_stiffness_front)} / {_g(c.cornering_stiffness_rear)}",
                _g(c.friction_coefficient),
                _servo(car.front_steer),
                _servo(car.rear_steer),
                _g(car.delay * 1000),
                _g(car.design_speed),
                f"{_g(car.body.length, 3)} x {_g(car.body.width, 3)}",
            ]
        )
    return markdown_table(header, rows)


def catalogue_sources() -> str:
    """Every catalogue car's ``source`` field, as a definition list."""
    from irs_gym.catalogue import get_vehicle, list_vehicles

    return "\n\n".join(f"`{name}`\n: {get_vehicle(name).source}" for name in list_vehicles())


def similitude_markdown() -> str:
    """Return the similitude table of the catalogue (each car at its design speed)."""
    from irs_gym.analysis.similitude_tables import similitude_table, similitude_table_markdown

    return similitude_table_markdown(similitude_table())


def controllers_table() -> str:
    """Every registered controller: name, summary, options."""
    import baselines
    from baselines.policy import policy_options

    rows = [
        [f"[`{name}`](#controller-{name.replace('_', '-')})", summary,
         ", ".join(f"`{o}`" for o in policy_options(name)) or "none"]
        for name, summary in baselines.list_policies(summaries=True).items()
    ]  # fmt: skip
    return markdown_table(["name", "controller", "options"], rows)


def descriptions_table(module_name: str, name: str, header: Sequence[str]) -> str:
    """Return a ``{key: description}`` mapping of a module as a two-column table.

    Parameters
    ----------
    module_name : str
        Dotted module name.
    name : str
        The mapping's name in it.
    header : sequence of str
        The two column titles.

    Returns
    -------
    str
        A Markdown table, keys as code.
    """
    mapping = getattr(importlib.import_module(module_name), name)
    return markdown_table(header, [[f"`{k}`", v] for k, v in mapping.items()])


PARAMETER_CLASSES: tuple[str, ...] = (
    "irs_gym.dynamics.reference.ReferenceConfig",
    "irs_gym.dynamics.chain.ChainConfig",
    "irs_gym.envs.config.RewardConfig",
    "irs_gym.dynamics.sensor_arm.SensorArmParams",
    "irs_gym.dynamics.treadmill.params.BeltParams",
    "irs_gym.dynamics.treadmill.params.PositionServoParams",
)
"""The parameter dataclasses whose defaults the testbed page lists."""


def parameter_defaults(path: str) -> str:
    """Return a parameter dataclass's fields: default and description, from its docstring.

    Parameters
    ----------
    path : str
        Dotted path of a dataclass with a numpydoc ``Parameters`` section.

    Returns
    -------
    str
        A Markdown table ``field | default | description``.
    """
    from numpydoc.docscrape import NumpyDocString

    from irs_docs.envpages import qualifier
    from irs_docs.markdown import to_myst

    module, _, name = path.rpartition(".")
    cls = getattr(importlib.import_module(module), name)
    described = {}
    for param in NumpyDocString(inspect.getdoc(cls) or "")["Parameters"]:
        for field_name in param.name.split(","):
            described[field_name.strip()] = " ".join(param.desc)
    rows = []
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = "(required)"
        text = to_myst(described.get(f.name, ""), qualifier(cls))
        rows.append([f"`{f.name}`", _show(default), text])
    return markdown_table(["field", "default", "description"], rows)


def _attribute_docs(module: Any) -> dict[str, str]:
    # The ``"""docstring"""`` under each module-level assignment.
    from sphinx.pycode import ModuleAnalyzer

    analyzer = ModuleAnalyzer.for_module(module.__name__)
    return {name: " ".join(doc) for (scope, name), doc in analyzer.find_attr_docs().items()}


def _show(value: Any) -> str:
    if isinstance(value, str):
        return value if " " in value else f"`{value}`"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, tuple) and value and all(isinstance(v, float) for v in value):
        return ", ".join(repr(v) for v in value)
    if isinstance(value, tuple) and all(isinstance(v, str) for v in value):
        return ", ".join(f"`{v}`" for v in value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = ", ".join(
            f"{f.name}={getattr(value, f.name)!r}" for f in dataclasses.fields(value)
        )
        return f"`{type(value).__name__}({fields})`"
    return f"`{value!r}`"


def _dataclass_rows(mapping: Mapping[str, Any]) -> str:
    # Three columns, so that the table fits a page's text column: the entry's first
    # field (its name), its description, and its other fields as ``field=value``
    # items (a cell that wraps between items; one column per field did not).
    items = list(mapping.values())
    fields = [f.name for f in dataclasses.fields(items[0])]
    described = "description" in fields
    others = [f for f in fields[1:] if f != "description"]
    rows = []
    for item in items:
        row = [_show(getattr(item, fields[0]))]
        if described:
            row.append(str(item.description))
        row.append(", ".join(f"{f} {_show(getattr(item, f))}" for f in others))
        rows.append(row)
    header = [fields[0], *(["description"] if described else []), "settings"]
    return markdown_table(header, rows)


def module_constants(module_name: str) -> str:
    """Return the public constants of a module with their docstrings: a value, or a table.

    A mapping of dataclass instances becomes a table (one row per entry, one
    column per field); any other constant one line.

    Parameters
    ----------
    module_name : str
        Dotted module name; its ``__all__`` lists the names.

    Returns
    -------
    str
        Markdown.
    """
    from irs_docs.markdown import to_myst

    module = importlib.import_module(module_name)
    docs = _attribute_docs(module)
    blocks: list[str] = []
    for name in getattr(module, "__all__", ()):
        value = getattr(module, name)
        if inspect.isclass(value) or inspect.isroutine(value) or inspect.ismodule(value):
            continue
        doc = to_myst(docs.get(name, ""))  # reST roles -> MyST, not left as raw text
        if (
            isinstance(value, Mapping)
            and value
            and all(dataclasses.is_dataclass(v) for v in value.values())
        ):
            blocks.append(f"`{name}`: {doc}\n\n{_dataclass_rows(value)}")
        else:
            blocks.append(f"- `{name}` = {_show(value)}: {doc}")
    out = ""
    for k, block in enumerate(blocks):
        bullet_run = k > 0 and block.startswith("- ") and blocks[k - 1].startswith("- ")
        out += ("\n" if bullet_run else "\n\n") + block
    return out.strip() + "\n"


def preset_tables(module_name: str) -> str:
    """Every ``*_config()`` preset of a module, called with no arguments: its fields.

    Parameters
    ----------
    module_name : str
        Dotted module name; its ``__all__`` lists the presets.

    Returns
    -------
    str
        Markdown: per preset a table ``field | value``.
    """
    module = importlib.import_module(module_name)
    out = []
    for name in getattr(module, "__all__", ()):
        func = getattr(module, name)
        if not (inspect.isfunction(func) and name.endswith("_config")):
            continue
        config = func()
        rows, nested = [], []
        for f in dataclasses.fields(config):
            value = getattr(config, f.name)
            if isinstance(value, tuple) and value and dataclasses.is_dataclass(value[0]):
                rows.append([f"`{f.name}`", f"{len(value)}, below"])
                nested.append((f.name, value))
            else:
                rows.append([f"`{f.name}`", _show(value)])
        summary = (inspect.getdoc(func) or "").splitlines()[0]
        out += [f"`{name}()`: {summary}", "", markdown_table(["field", "value"], rows), ""]
        for field_name, items in nested:
            columns = [f.name for f in dataclasses.fields(items[0])]
            table = markdown_table(
                columns, [[_show(getattr(i, c)) for c in columns] for i in items]
            )
            out += [f"`{name}().{field_name}`:", "", table, ""]
    return "\n".join(out).strip() + "\n"
