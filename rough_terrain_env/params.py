"""The robot's parameter set, as the Rust core defines it.

The core owns the defaults, the JSON format and the validation (``rust/rough-terrain-core/src/
params.rs`` says where every number comes from); this class is a typed view over it.

>>> p = Params.defaults()
>>> p["suspension.stiffness"]
500.0
>>> q = p.with_overrides({"tire.friction": 0.8})
>>> q["tire.friction"]
0.8
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rough_terrain_env import _core


def plain(value: Any, path: str = "") -> Any:
    """``value`` as plain JSON data: NumPy scalars and arrays become Python numbers and lists,
    tuples become lists. A NaN or infinite number raises
    :class:`~rough_terrain_env.ParameterError`, and a value JSON cannot hold
    :class:`~rough_terrain_env.ParameterTypeError`, both naming ``path`` (the dotted field)
    and the value."""
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        if not math.isfinite(f):
            raise _core.ParameterError(f"invalid value for `{path}`: {f} (must be finite)")
        return f
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for key, item in value.items():
            if not isinstance(key, str):
                raise _core.ParameterTypeError(
                    f"invalid key {key!r} in `{path or 'the mapping'}`: keys must be strings"
                )
            out[key] = plain(item, f"{path}.{key}" if path else key)
        return out
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return plain(value.item(), path)
    if isinstance(value, (list, tuple, np.ndarray)):
        return [plain(item, f"{path}[{i}]") for i, item in enumerate(value)]
    raise _core.ParameterTypeError(
        f"invalid value for `{path}`: {value!r} ({type(value).__name__} is not a number, "
        "string, boolean, list or mapping)"
    )


def to_json(value: Any, path: str = "") -> str:
    """:func:`plain` as JSON text."""
    return json.dumps(plain(value, path), allow_nan=False)


class Params:
    """An immutable, validated parameter set. Create with :meth:`defaults`, :meth:`from_dict`,
    :meth:`load` or :meth:`with_overrides`."""

    __slots__ = ("_json", "_tree")

    def __init__(self, json_text: str) -> None:
        self._json = _core.validate_params_json(json_text)
        self._tree: dict[str, Any] = json.loads(self._json)

    @classmethod
    def defaults(cls) -> Params:
        """The thesis's robot (Table 3.1, Appendix A) plus the documented assumptions."""
        return cls(_core.default_params_json())

    @classmethod
    def from_dict(cls, tree: Mapping[str, Any]) -> Params:
        """A full parameter tree, as :meth:`to_dict` returns it."""
        return cls(to_json(tree))

    @classmethod
    def load(cls, path: str | Path) -> Params:
        """Reads a JSON file written by :meth:`save`."""
        return cls(Path(path).read_text())

    def save(self, path: str | Path) -> None:
        """Writes the set as JSON."""
        Path(path).write_text(self._json)

    def to_json(self) -> str:
        """The set as JSON text (the core's format)."""
        return self._json

    def to_dict(self) -> dict[str, Any]:
        """A deep copy of the parameter tree."""
        result: dict[str, Any] = json.loads(self._json)
        return result

    def with_overrides(self, overrides: Mapping[str, Any]) -> Params:
        """A new set with ``{"group.field": value}`` applied; all or nothing.

        Raises :class:`~rough_terrain_env.UnknownParameterError` for a name that does not exist
        and :class:`~rough_terrain_env.ParameterError` for a value outside its domain.
        """
        if not isinstance(overrides, Mapping):
            raise TypeError(f"overrides must be a mapping, got {type(overrides).__name__}")
        patch = {name: plain(value, name) for name, value in overrides.items()}
        return Params(_core.override_params_json(self._json, json.dumps(patch)))

    def with_effects(self, effects: Mapping[str, Mapping[str, float] | None]) -> Params:
        """A new set with unmodelled effects switched on (all or nothing).

        ``{"drive_latency": None}`` sets the effect's parameters to the registry's default
        magnitudes (:func:`unmodelled_effects`); ``{"battery_sag": {"fraction": 0.3}}`` sets the
        given ones (the others of that effect keep their values). Raises
        :class:`~rough_terrain_env.ParameterError` for an unknown effect or a value outside its
        bounds.
        """
        registry = {e["name"]: e for e in unmodelled_effects()}
        overrides: dict[str, float] = {}
        for name, values in effects.items():
            if name not in registry:
                raise _core.ParameterError(
                    f"invalid value for `effect`: {name} (unknown unmodelled effect; expected "
                    f"one of {', '.join(registry)})")
            if values is None:
                values = {q["name"]: q["default"] for q in registry[name]["params"]}
            for param, value in values.items():
                overrides[f"unmodelled.{name}.{param}"] = value
        return self.with_overrides(overrides)

    def names(self) -> list[str]:
        """Every scalar parameter's dotted name."""
        return list(_flatten(self._tree))

    def __getitem__(self, name: str) -> Any:
        node: Any = self._tree
        for key in name.split("."):
            if isinstance(node, dict) and key in node:
                node = node[key]
            elif isinstance(node, list) and key.isdigit() and int(key) < len(node):
                node = node[int(key)]
            else:
                raise _core.UnknownParameterError(f"unknown parameter `{name}`")
        return node

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Params) and self._tree == other._tree

    def __hash__(self) -> int:
        return hash(self._json)

    def __repr__(self) -> str:
        return f"Params({self._tree!r})"


def unmodelled_effects() -> list[dict[str, Any]]:
    """The core's registry of unmodelled effects: per effect its ``name``, ``kind`` (drive,
    chassis, tire, terrain or sensor), ``description`` and ``params`` (``name``, ``unit``,
    ``default`` magnitude, ``min``, ``max``); a parameter's dotted name is
    ``unmodelled.<effect>.<param>``, 0 by default (the nominal model)."""
    effects: list[dict[str, Any]] = _core.unmodelled_effects()["effects"]
    return effects


def _flatten(node: Any, prefix: str = "") -> Iterator[str]:
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _flatten(value, f"{prefix}.{key}" if prefix else key)
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _flatten(value, f"{prefix}.{i}")
    else:
        yield prefix
