"""Command-line values converted as typer converts them, without importing pydantic.

typer (0.29) converts every option's value, defaults included, with a pydantic ``TypeAdapter``
built on first use: importing pydantic and building the adapters of one command cost ~0.3 s of
CPU, a third of a short ``tpi-logs plan``. ``light_values`` gives the options whose type is
plain (``str``, ``bool``, ``int``, ``float``, ``Path`` or a list of them, no parser) a
converter that handles the unambiguous cases itself, with typer's results: a string as it is,
a decimal integer or float by ``int``/``float`` (inside the option's ``min``/``max``, if any),
a path by ``Path`` and then typer's own checks (``coerce_cli_path``: existence, readability,
as the option asks). Anything else (a value that is not plainly a number, a number outside the
bounds, an empty path) goes to typer's own converter, which gives typer's result (clamped, if
the option clamps) and typer's error message. Where typer's internals are not as expected the
command is left as typer made it.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

_INT = re.compile(r"-?(?:0|[1-9][0-9]*)")
_FLOAT = re.compile(r"-?(?:0|[1-9][0-9]*)(?:\.[0-9]+)?(?:[eE][-+]?[0-9]+)?")
_UNSURE = object()


def light_values(command: Any) -> Any:
    """Give ``command``'s (and its subcommands') plain options the light converter."""
    try:
        from typer._coercion import RuntimeParam, build_runtime_param
        from typer._param_types import coerce_cli_path
    except ImportError:  # another typer: keep its converters
        return command
    light = _light_class(RuntimeParam, build_runtime_param, coerce_cli_path)
    _install(command, light)
    return command


def _install(command: Any, light: type) -> None:
    for sub in getattr(command, "commands", {}).values():
        _install(sub, light)
    for param in command.params:
        _give(param, light)
    help_option = command.get_help_option  # made per context: --help is a bool option too

    def lightened(ctx: Any) -> Any:
        option = help_option(ctx)
        if option is not None:
            _give(option, light)
        return option

    command.get_help_option = lightened


def _give(param: Any, light: type) -> None:
    """Install ``light`` as ``param``'s converter if its type is plain (module docstring)."""
    descriptor = getattr(param, "type_descriptor", None)
    if descriptor is None or getattr(param, "_runtime_param", _UNSURE) is not None:
        return
    info = descriptor.parameter_info
    annotation = descriptor.annotation
    item = annotation.__args__[0] if getattr(annotation, "__origin__", None) is list else None
    if (item or annotation) not in (str, bool, int, float, Path) or descriptor.is_file:
        return
    bounded = info.min is not None or info.max is not None
    if info.parser is not None or (bounded and (item or annotation) not in (int, float)):
        return
    param._runtime_param = light(parameter_info=info, annotation=annotation)


def _light_class(runtime_param: type, build_runtime_param: Any, coerce_cli_path: Any) -> type:
    """A typer ``RuntimeParam`` (a frozen dataclass) converting plain values itself."""

    class Light(runtime_param):  # type: ignore[misc, valid-type]
        def _coerce_value(self, value: Any, param: Any, ctx: Any) -> Any:
            annotation = self.annotation
            if getattr(annotation, "__origin__", None) is list:
                if not isinstance(value, list | tuple):
                    return self._typer(value, param, ctx)
                kind = annotation.__args__[0]
                items = [self._one(kind, v, param, ctx) for v in value]
                if any(i is _UNSURE for i in items):
                    return self._typer(value, param, ctx)
                return items
            one = self._one(annotation, value, param, ctx)
            return self._typer(value, param, ctx) if one is _UNSURE else one

        def _one(self, kind: type, value: Any, param: Any, ctx: Any) -> Any:
            if kind is str:
                return value if isinstance(value, str) else _UNSURE
            if kind is Path:
                if isinstance(value, str) and value:
                    value = Path(value)
                if not isinstance(value, Path):
                    return _UNSURE
                return coerce_cli_path(
                    value, self.parameter_info, path_type=Path, param=param, ctx=ctx
                )
            if kind is bool:
                return value if isinstance(value, bool) else _UNSURE
            number: Any = _UNSURE
            if isinstance(value, kind) and not isinstance(value, bool):
                number = value
            elif isinstance(value, str):
                if kind is int and _INT.fullmatch(value):
                    number = int(value)
                elif kind is float and _FLOAT.fullmatch(value):
                    number = float(value)
            return number if number is _UNSURE or self._within(number) else _UNSURE

        def _within(self, number: float) -> bool:
            """``number`` inside the option's bounds (typer's ``ge``/``le``: inclusive)."""
            low, high = self.parameter_info.min, self.parameter_info.max
            return (low is None or number >= low) and (high is None or number <= high)

        def _typer(self, value: Any, param: Any, ctx: Any) -> Any:
            """typer's own conversion (pydantic), for values not plainly of the type."""
            typer_param = build_runtime_param(param.type_descriptor)
            return typer_param._coerce_value(value, param=param, ctx=ctx)

    return Light
