"""``--help`` in the command line's words: option values named N, NUMBER, TEXT or PATH."""

from typing import Any

_TYPE_WORDS = {"int": "N", "float": "NUMBER", "str": "TEXT", "path": "PATH", "Path": "PATH"}


def type_labels(command: Any) -> Any:
    """Help without Python types (``<bool>``, ``<list[Path]>``): flags and arguments show none,
    option values a word (N, NUMBER, TEXT, PATH); explicit metavars (ID, FILE.rrd) stay."""
    for sub in getattr(command, "commands", {}).values():
        type_labels(sub)
    for param in command.params:
        shown = param.display_type_rich

        argument = param.param_type_name == "argument"

        def label(ctx: Any, shown: Any = shown, argument: bool = argument) -> str | None:
            text = shown(ctx)
            if argument or text is None or not text.startswith("<"):
                return None if argument else text
            inner = text.strip("<>.")
            many = inner.startswith("list[")
            word = _TYPE_WORDS.get(inner.removeprefix("list[").rstrip("]"))
            if inner == "bool" or word is None:
                return None
            return f"{word}..." if many else word

        param.display_type_rich = label
    help_option = command.get_help_option

    def plain_help(ctx: Any) -> Any:
        option = help_option(ctx)
        if option is not None:
            option.display_type_rich = lambda ctx: None
        return option

    command.get_help_option = plain_help
    return command
