"""Where the package's data files live, in a source checkout and once installed."""

import sys
from pathlib import Path


def _ament_share() -> list[Path]:
    """The package's share directory from the ament index (a colcon install), if any."""
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        return []
    try:
        return [Path(get_package_share_directory("rotor_sim")) / "config"]
    except (LookupError, OSError):  # not in the index, or no AMENT_PREFIX_PATH at all
        return []


def config_dir() -> Path:
    """Directory holding the params YAML files (``config/``)."""
    candidates = [
        Path(__file__).resolve().parents[1] / "config",  # source checkout / editable install
        *_ament_share(),  # colcon install
        Path(sys.prefix) / "share" / "rotor_sim" / "config",  # pip install
    ]
    for candidate in candidates:
        if (candidate / "transmission.yaml").is_file():
            return candidate
    raise FileNotFoundError(
        "rotor_sim config directory not found; looked in " + ", ".join(map(str, candidates))
    )


def default_config() -> Path:
    """The default transmission description (the seed paper's system)."""
    return config_dir() / "transmission.yaml"


def scenario_file(name: str) -> Path:
    """Path of ``config/scenarios/<name>.yaml``."""
    return config_dir() / "scenarios" / f"{name}.yaml"


def resolve_scenario(name: str) -> Path:
    """A scenario given by name (``config/scenarios/<name>.yaml``) or by path (a ``.yaml``
    / ``.yml`` name, or any file that exists).

    Raises:
        ConfigError: a name with no scenario file; the message lists the names there are.
    """
    from rotor_sim.model.config import ConfigError

    path = Path(name)
    if path.suffix in (".yaml", ".yml") or path.is_file():
        return path
    path = scenario_file(name)
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in path.parent.glob("*.yaml")))
        raise ConfigError(f"scenario {name!r}: no {path} (scenarios: {known})")
    return path
