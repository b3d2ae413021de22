"""Registry of effects, so pipelines, the CLI and the benchmark find them by name.

An effect module registers its public function with :func:`register`; its image inputs
are the first positional parameters, every other keyword parameter (with its default and
annotation) is a pipeline parameter. Adding an effect adds a module under
``gpgpu_fx/effects`` and touches no scheduler code: the modules are discovered here.

The pipeline checks parameters against the function itself
(:meth:`EffectSpec.check_param`: the annotation, else the default's type), so an effect
documents its parameters once, in its signature.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import pkgutil
import types
import typing
from dataclasses import dataclass, field
from typing import Any, Callable, Literal, Union

import numpy as np

from .errors import UsageError


@dataclass
class EffectSpec:
    """What the scheduler knows of one effect."""

    name: str
    func: Callable[..., Any]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    params: dict[str, inspect.Parameter] = field(default_factory=dict)
    optional_inputs: tuple[str, ...] = ()
    pointwise: bool = False
    doc: str = ""
    _hints: dict[str, Any] | None = field(default=None, repr=False)

    @functools.cached_property
    def takes_device(self) -> bool:
        """Whether the function takes ``device=`` (looked up once, not per call)."""
        return "device" in inspect.signature(self.func).parameters

    @property
    def image_params(self) -> tuple[str, ...]:
        """Every parameter that takes an image (required, then optional)."""
        return self.inputs + self.optional_inputs

    def param_type(self, name: str) -> Any:
        """The evaluated annotation of parameter ``name`` (``inspect.Parameter.empty``
        when there is none; the default's type is used then)."""
        if self._hints is None:
            try:
                self._hints = typing.get_type_hints(self.func)
            except Exception:  # noqa: BLE001 - an unresolvable hint falls back to the default
                self._hints = {}
        tp = self._hints.get(name, inspect.Parameter.empty)
        if tp is inspect.Parameter.empty:
            default = self.params[name].default
            if default is not inspect.Parameter.empty and default is not None:
                tp = type(default)
        return tp

    def check_param(self, name: str, value: Any, where: str | None = None) -> Any:
        """``value`` converted to what parameter ``name`` takes, or a one-line UsageError.

        Checked against the annotation (``int``, ``float``, ``bool``, ``str``,
        ``Literal[...]``, ``X | None``, ``tuple[...]``), else the default's type. A
        ``"none"`` string means None where None is allowed (TOML has no null).
        """
        where = where or self.name
        if name not in self.params:
            known = ", ".join(self.params) or "none"
            raise UsageError(f"{where}: effect {self.name!r} has no parameter {name!r}; "
                             f"its parameters: {known}")
        tp = self.param_type(name)
        ok, out = _coerce(value, tp)
        if not ok:
            raise UsageError(f"{where}: parameter {name!r} of {self.name!r} takes "
                             f"{type_name(tp)}, got {value!r}")
        return out


_REGISTRY: dict[str, EffectSpec] = {}
_discovered = False


def register(
    name: str,
    inputs: tuple[str, ...] = ("image",),
    outputs: tuple[str, ...] = ("image",),
    optional_inputs: tuple[str, ...] = (),
    pointwise: bool = False,
    reads_half: bool | tuple[str, ...] = False,
) -> Callable:
    """Decorator: register ``func`` as effect ``name``; returns ``func`` called through
    the shared effect boundary (:func:`gpgpu_fx.image.effect_call`: metadata passed on,
    half widened and narrowed, float64 and pyopencl arrays taken, empty images refused).

    Parameters
    ----------
    inputs
        Names of the image inputs, the function's first positional parameters.
    outputs
        Names of the outputs; a function with several returns a tuple in this order.
    optional_inputs
        Keyword parameters that take an image but may be left unconnected
        (``depth`` of MLAA, ``back_position`` of SSAO).
    pointwise
        True when each output pixel depends only on the same input pixel (fusable).
    reads_half
        True when the effect's kernels read and write float16 themselves (a tuple: only
        those image inputs); other half inputs are widened to float32 on the device and,
        when the first input was widened, float32 outputs narrowed back, so every effect
        takes half images.
    """

    def deco(func: Callable) -> Callable:
        from .image import effect_call

        sig = inspect.signature(func)
        params = {
            k: p
            for k, p in sig.parameters.items()
            if k not in inputs and k not in optional_inputs and k != "device"
            and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
        }
        doc = (inspect.getdoc(func) or "").split("\n\n")[0]
        spec = EffectSpec(name, func, tuple(inputs), tuple(outputs), params,
                          tuple(optional_inputs), pointwise, doc)
        wrapped = effect_call(func, tuple(inputs) + tuple(optional_inputs), reads_half,
                              check=spec.check_param)
        spec.func = wrapped
        _REGISTRY[name] = spec
        return wrapped

    return deco


def type_name(tp: Any) -> str:
    """A short readable name of a type annotation (``float or None``, ``one of 'a', 'b'``)."""
    origin = typing.get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin in (Union, types.UnionType):
        return " or ".join(type_name(a) for a in typing.get_args(tp))
    if tp is type(None):
        return "None"
    if origin in (tuple, list):
        return f"a list of {', '.join(type_name(a) for a in typing.get_args(tp) if a is not Ellipsis)}"
    return getattr(tp, "__name__", str(tp))


def _coerce(value: Any, tp: Any) -> tuple[bool, Any]:
    """(accepted, converted value) of ``value`` for annotation ``tp``."""
    if tp is inspect.Parameter.empty or tp is Any:
        return True, value
    origin = typing.get_origin(tp)
    if origin in (Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None or (isinstance(value, str) and value.lower() == "none"):
            if type(None) in args:
                return True, None
        for a in args:
            if a is type(None):
                continue
            ok, out = _coerce(value, a)
            if ok:
                return True, out
        return False, value
    if origin is Literal:
        return (value in typing.get_args(tp)), value
    if tp is type(None):
        return value is None, value
    if isinstance(value, np.generic):  # numpy scalars count as the Python values they hold
        value = value.item()
    if tp is bool:
        return isinstance(value, bool), value
    if tp is int:
        if isinstance(value, bool):
            return False, value
        if isinstance(value, int):
            return True, value
        if isinstance(value, float) and value.is_integer():
            return True, int(value)
        return False, value
    if tp is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            try:
                return True, float(value)
            except OverflowError:  # an int beyond float's range
                return False, value
        return False, value
    if tp is str:
        return isinstance(value, str), value
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            return False, value
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        if not args:
            return True, origin(value)
        if origin is tuple and Ellipsis not in typing.get_args(tp) and len(args) != len(value):
            return False, value
        out = []
        for i, v in enumerate(value):
            ok, o = _coerce(v, args[min(i, len(args) - 1)])
            if not ok:
                return False, value
            out.append(o)
        return True, origin(out)
    if isinstance(tp, type):
        return isinstance(value, tp), value
    return True, value  # an annotation we do not model: let the effect check it


def _discover() -> None:
    global _discovered
    if _discovered:
        return
    from . import effects

    for mod in pkgutil.iter_modules(effects.__path__):
        if not mod.name.startswith("_"):
            importlib.import_module(f"{effects.__name__}.{mod.name}")
    _discovered = True


def get(name: str) -> EffectSpec:
    """The effect registered as ``name``; a UsageError lists the known ones."""
    _discover()
    try:
        return _REGISTRY[name]
    except KeyError:
        known = ", ".join(sorted(_REGISTRY))
        raise UsageError(f"unknown effect {name!r}; known effects: {known}") from None


def all_effects() -> dict[str, EffectSpec]:
    """Every registered effect, by name."""
    _discover()
    return dict(_REGISTRY)
