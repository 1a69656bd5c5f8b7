"""The one exception type the CLI turns into a one-line message and exit code 2."""


class VantageError(Exception):
    """Bad input or an impossible request, described in one line with its fix.

    Everything user-facing raises this (or a subclass) instead of letting a
    library traceback escape; ``vantage.cli.main`` prints ``vantage: error: <msg>``.
    """


class SettingError(VantageError):
    """A bad value of one named setting. The library describes the setting (``rollouts = 0: give at least
    1``); the caller's front end names it its own way: the CLI as its flag (``--rollouts 0: …``), a config
    loader as its key."""

    def __init__(self, setting: str, value: object, fix: str) -> None:
        self.setting, self.value, self.fix = setting, value, fix
        super().__init__(f"{setting} = {value}: {fix}")

    def as_flag(self) -> str:
        """The message as the CLI says it: the setting as its flag, ``--noise-deg -1: …``."""
        return f"--{self.setting.replace('_', '-')} {self.value}: {self.fix}"


def validation_message(exc: Exception) -> str:
    """A pydantic ``ValidationError`` as one line naming the key and the fix (its first problem).

    A typo shows as an unknown key *and* a missing one; the unknown key is named, since that is the fix.
    """
    errors = exc.errors() if callable(getattr(exc, "errors", None)) else []  # type: ignore[attr-defined]
    if not errors:
        return str(exc).splitlines()[0]
    err = sorted(errors, key=lambda e: e["type"] != "extra_forbidden")[0]
    where = ".".join(str(p) for p in err["loc"]) or "config"
    if err["type"] == "extra_forbidden":
        return f"unknown key {where!r}: remove it or fix its spelling"
    if err["type"] == "missing":
        return f"missing key {where!r}"
    return f"{where}: {str(err['msg']).removeprefix('Value error, ')}"
