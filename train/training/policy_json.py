"""What ``policy.json`` holds as plain data: a policy's keyword arguments and its spaces.

:mod:`train.training.policy_files` writes them with :func:`encode_value` and
:func:`encode_space`; :mod:`train.training.safe_loading` reads them back with
:func:`decode_value` and :func:`decode_space`. Keyword arguments are JSON with
three markers: ``{"__tuple__": [...]}`` (a tuple), ``{"__torch__": "nn.Tanh"}``
(a class of ``torch.nn`` or ``torch.optim``, read back through
:func:`train.training.hyperparams.parse_expression`, which refuses the rest) and
``{"__float__": "inf"}`` (a non-finite float). A space is a Box (its shape, dtype
and bounds) or a Dict of Boxes (its keys in order and each Box).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from irs_gym.validation import ParameterError
from train.common.errors import one_line

__all__ = ["Unencodable", "decode_space", "decode_value", "encode_space", "encode_value"]


class Unencodable(Exception):
    """A policy keyword argument or space that plain data cannot describe."""


def _torch_class_name(value: type) -> str | None:
    import torch

    for prefix, namespace in (("nn", torch.nn), ("optim", torch.optim)):
        if getattr(namespace, value.__name__, None) is value:
            return f"{prefix}.{value.__name__}"
    return None


def encode_value(value: Any) -> Any:
    """Return a policy keyword argument as JSON data, tuples and torch classes marked.

    Parameters
    ----------
    value : Any
        None, a bool, int, float or str, a list, tuple or str-keyed dict of
        these, or a class of ``torch.nn`` or ``torch.optim``.

    Returns
    -------
    Any
        The JSON data.

    Raises
    ------
    Unencodable
        If ``value`` (or an item of it) is none of those.
    """
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else {"__float__": repr(value)}
    if isinstance(value, list):
        return [encode_value(v) for v in value]
    if isinstance(value, tuple):
        return {"__tuple__": [encode_value(v) for v in value]}
    if isinstance(value, dict) and all(isinstance(k, str) for k in value):
        return {k: encode_value(v) for k, v in value.items()}
    if isinstance(value, type):
        name = _torch_class_name(value)
        if name is not None:
            return {"__torch__": name}
    raise Unencodable(repr(value))


def decode_value(value: Any, where: str) -> Any:
    """Return the policy keyword argument that :func:`encode_value` wrote as ``value``.

    Parameters
    ----------
    value : Any
        The JSON data.
    where : str
        The file it was read from (named in the errors).

    Returns
    -------
    Any
        The keyword argument.

    Raises
    ------
    ParameterError
        If ``value`` holds what no keyword argument can be, or a ``__torch__``
        marker names no allowed torch class.
    ValueError
        If a ``__float__`` marker holds no number.
    """
    from train.training.hyperparams import parse_expression

    if isinstance(value, list):
        return [decode_value(v, where) for v in value]
    if isinstance(value, dict):
        if set(value) == {"__tuple__"}:
            return tuple(decode_value(v, where) for v in value["__tuple__"])
        if set(value) == {"__torch__"}:
            # nn.<Module> / optim.<Optimizer> only (parse_expression refuses the rest).
            return parse_expression(str(value["__torch__"]))
        if set(value) == {"__float__"}:
            return float(str(value["__float__"]))
        return {str(k): decode_value(v, where) for k, v in value.items()}
    if value is None or isinstance(value, bool | int | float | str):
        return value
    raise ParameterError(f"{where!r} holds {value!r}, which no policy argument can be")


def _encode_box(space: Any) -> dict[str, Any]:
    from gymnasium import spaces

    if type(space) is not spaces.Box:
        raise Unencodable(repr(space))
    return {
        "type": "Box",
        "shape": list(space.shape),
        "dtype": str(space.dtype),
        "low": [encode_value(float(x)) for x in space.low.reshape(-1)],
        "high": [encode_value(float(x)) for x in space.high.reshape(-1)],
    }


def encode_space(space: Any) -> dict[str, Any]:
    """Return a Box, or a Dict of Boxes (the ``privileged=True`` observation), as JSON data.

    Parameters
    ----------
    space : gymnasium.spaces.Space
        The space.

    Returns
    -------
    dict
        ``type``, and for a Box ``shape``, ``dtype``, ``low``, ``high``; for a
        Dict ``keys`` (in order) and ``spaces`` (each Box).

    Raises
    ------
    Unencodable
        If ``space`` is neither (or a Dict with a key that is not a str).
    """
    from gymnasium import spaces

    if type(space) is spaces.Dict:
        keys = list(space.spaces)
        if not all(isinstance(k, str) for k in keys):
            raise Unencodable(repr(space))
        return {"type": "Dict", "keys": keys, "spaces": {k: _encode_box(space[k]) for k in keys}}
    return _encode_box(space)


def _decode_box(data: Any, where: str) -> Any:
    from gymnasium import spaces

    if data["type"] != "Box" or data["dtype"] not in ("float32", "float64"):
        raise ValueError(f"type {data['type']!r} of dtype {data['dtype']!r}")
    shape = tuple(int(n) for n in data["shape"])
    low = np.asarray([decode_value(x, where) for x in data["low"]], np.float64).reshape(shape)
    high = np.asarray([decode_value(x, where) for x in data["high"]], np.float64).reshape(shape)
    return spaces.Box(low.astype(data["dtype"]), high.astype(data["dtype"]), dtype=data["dtype"])


def decode_space(data: Any, where: str, name: str) -> Any:
    """Return the space that :func:`encode_space` wrote as ``data``.

    Parameters
    ----------
    data : Any
        The JSON data.
    where : str
        The file it was read from (named in the errors).
    name : str
        What the space is (``observation_space``, ``action_space``), named in the errors.

    Returns
    -------
    gymnasium.spaces.Box or gymnasium.spaces.Dict
        The space.

    Raises
    ------
    ParameterError
        One line naming ``where`` and ``name`` if ``data`` describes no Box of
        float32 or float64 and no Dict of them in gymnasium's key order.
    """
    from gymnasium import spaces

    try:
        if data["type"] != "Dict":
            return _decode_box(data, where)
        keys = [str(k) for k in data["keys"]]
        if len(set(keys)) != len(keys) or set(keys) != set(data["spaces"]):
            raise ValueError(f"keys {keys!r} and spaces {sorted(data['spaces'])!r} differ")
        boxes = {k: _decode_box(data["spaces"][k], where) for k in keys}
        space = spaces.Dict(boxes)
        if list(space.spaces) != keys:  # gymnasium sorts a mapping's keys
            raise ValueError(f"keys {keys!r} out of gymnasium's order {list(space.spaces)!r}")
        return space
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ParameterError(
            f"{where!r} holds no readable {name} (a Box space, or a Dict of Box spaces): "
            f"{one_line(exc)}"
        ) from None
