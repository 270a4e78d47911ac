"""The engine's output channels, in order: the accelerometer sample table's fields too
(DESIGN.md §3), so the simulator, its messages and the diagnostics agree on one layout."""

CHANNELS: tuple[str, ...] = ("ax", "ay", "az", "tacho")
#: The accelerometer's channels, the columns of ``Block.accel``: all but the tachometer.
ACCEL_CHANNELS = CHANNELS[:3]
#: The channel along the axle-box bearings' radial load (the wheel load, vertical): where a
#: bearing defect is judged (``DiagnosisConfig.bearing_channels``).
LOAD_CHANNEL = "az"
