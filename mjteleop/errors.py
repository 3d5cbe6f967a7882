"""The base of every error mjteleop reports to a user as one line (the CLI exits with code 2)."""


class MjteleopError(Exception):
    """Bad input or an unusable environment: a file, a device, a name that does not fit."""
