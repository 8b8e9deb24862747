"""Typed errors shared by the core, the plugins and the CLI."""


class InputError(ValueError):
    """Bad input named by field and value; the CLI prints it as one line and exits 2."""

    def __init__(self, field: str, value: object, reason: str):
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{field} = {_short(value)}: {reason}")


class WorkspaceError(InputError):
    """A pose the platform cannot reach: stroke, joint angle or singularity."""


class ConvergenceError(RuntimeError):
    """An iterative solve (forward kinematics) that did not converge."""


def _short(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."
