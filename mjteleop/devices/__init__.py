"""Input devices: each turns operator input into a :class:`~mjteleop.command.Command`."""

from mjteleop.devices.device import Device, DeviceError, Observation

__all__ = ["Device", "DeviceError", "Observation"]
