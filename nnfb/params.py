"""Hyper-parameters in the scikit-learn manner, without importing scikit-learn.

A class whose ``__init__`` only stores its keyword arguments (we write them as ``@dataclass(kw_only=True,
eq=False)`` fields, declared once with their types and defaults) gets from :class:`HasParams`:

- ``get_params()`` / ``set_params(**params)``, read from the ``__init__`` signature as scikit-learn's
  ``BaseEstimator`` does (``sklearn.base.clone`` works on these objects);
- ``params``: the typed, read-only view — each value checked against its annotation (``int``, ``float``, ``str``,
  ``None``) and converted to it, so ``lam=0`` and ``lam=0.0`` (or a NumPy float) are the same setting;
- ``params_key``: canonical JSON of the name and ``params``, the one key every cache of a configured object uses.

scikit-learn is not imported here on purpose: ``feedback --method nnfb`` must not pay for it.
:func:`check_param` is the one wording of a bad hyper-parameter: "eps must be in (0, 1), got 1.5."
"""

from __future__ import annotations

import inspect
import json
import numbers
import types
import typing
import weakref
from collections.abc import Mapping
from typing import Any, Self

import numpy as np

from nnfb.errors import InputError
from nnfb.text import names_text

ParamValue = bool | int | float | str | None
"""What a hyper-parameter may hold: immutable scalars only, so that a setting hashes and serialises one way."""


def check_param(ok: bool, name: str, requirement: str, value: Any) -> None:
    """Raise :class:`InputError` "``name`` must be ``requirement``, got ``value``." unless ``ok``.

    Write the condition so that NaN fails it (``0 < eps < 1``, not ``not (eps <= 0 or eps >= 1)``).
    """
    if not ok:
        shown = value.item() if isinstance(value, np.generic) else value
        raise InputError(f"{name} must be {requirement}, got {shown!r}.")


class HasParams:
    """``get_params``/``set_params``/``params``/``params_key`` from the ``__init__`` signature (see the module)."""

    @classmethod
    def param_names(cls) -> tuple[str, ...]:
        """The hyper-parameters: ``__init__``'s named parameters, in signature order."""
        return tuple(_param_types(cls))

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The hyper-parameters as stored (scikit-learn's contract; ``deep`` is accepted for compatibility)."""
        return {name: getattr(self, name) for name in self.param_names()}

    def set_params(self, **params: Any) -> Self:
        """Set hyper-parameters by name and return ``self``; an unknown name is an :class:`InputError`."""
        names = self.param_names()
        for name, value in params.items():
            if name not in names:
                raise InputError(
                    f"{type(self).__name__} has no parameter {name!r}; its parameters are {names_text(names)}."
                )
            setattr(self, name, value)
        return self

    @property
    def params(self) -> Mapping[str, ParamValue]:
        """The hyper-parameters, each checked against its annotation and converted to it; read-only."""
        return types.MappingProxyType(self._typed_params())

    def validate_params(self) -> None:
        """Raise :class:`InputError` for a hyper-parameter of the wrong type; subclasses add their range checks
        (with :func:`check_param`) after calling this."""
        self._typed_params()

    def _typed_params(self) -> dict[str, ParamValue]:
        owner = self.params_name()
        return {
            name: _typed(owner, name, getattr(self, name), allowed)
            for name, allowed in _param_types(type(self)).items()
        }

    @property
    def params_key(self) -> str:
        """Canonical JSON of :meth:`params_name` and :attr:`params`: equal settings, equal keys."""
        document = {"name": self.params_name(), "params": dict(self.params)}
        return json.dumps(document, sort_keys=True, separators=(",", ":"), ensure_ascii=False)

    def params_name(self) -> str:
        """What :attr:`params_key` names (the class name; feedback methods use their registry name)."""
        return type(self).__name__

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"


_PARAM_TYPES: weakref.WeakKeyDictionary[type, dict[str, tuple[type, ...] | None]] = weakref.WeakKeyDictionary()


def _param_types(cls: type) -> dict[str, tuple[type, ...] | None]:
    """Per ``__init__`` parameter, the types its annotation allows (None: not annotated, anything goes)."""
    known = _PARAM_TYPES.get(cls)
    if known is None:
        known = _PARAM_TYPES[cls] = _read_param_types(cls)
    return known


def _read_param_types(cls: type) -> dict[str, tuple[type, ...] | None]:
    init = cls.__init__  # type: ignore[misc]  # reading, not calling, the constructor
    if init is object.__init__:
        return {}
    hints = typing.get_type_hints(init)
    out: dict[str, tuple[type, ...] | None] = {}
    for parameter in list(inspect.signature(init).parameters.values())[1:]:
        if parameter.kind in (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD):
            continue
        annotation = hints.get(parameter.name, Any)
        if annotation is Any:
            out[parameter.name] = None
        elif isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
            out[parameter.name] = typing.get_args(annotation)
        else:
            out[parameter.name] = (annotation,)
    return out


def _typed(owner: str, name: str, value: Any, allowed: tuple[type, ...] | None) -> ParamValue:
    """``value`` converted to the first of ``allowed`` it fits (an int fits a float, a bool fits neither)."""
    if allowed is None:
        return value
    if value is None:
        if type(None) in allowed:
            return None
    elif isinstance(value, (bool, np.bool_)):
        if bool in allowed:
            return bool(value)
    elif isinstance(value, str):
        if str in allowed:
            return value
    elif isinstance(value, numbers.Integral) and int in allowed:
        return int(value)
    elif isinstance(value, numbers.Real) and float in allowed:
        return float(value)
    wanted = " or ".join("None" if t is type(None) else t.__name__ for t in allowed)
    raise InputError(f"{owner}: parameter {name!r} must be {wanted}, got {value!r}.")


__all__ = ["HasParams", "ParamValue", "check_param"]
