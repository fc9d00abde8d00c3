"""Errors a user can act on. The CLI turns each into one line and an exit status."""


class UserError(Exception):
    """Bad input: unknown scene, bad option, impossible parameters, a corrupt file (exit 2)."""

    exit_status = 2


class InstabilityError(Exception):
    """The run went unstable and was stopped with a diagnosis (exit 3)."""

    exit_status = 3

    def __init__(self, message: str, diagnosis: dict | None = None):
        super().__init__(message)
        self.diagnosis = diagnosis or {}
