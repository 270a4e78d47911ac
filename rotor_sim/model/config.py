"""The transmission description: typed, validated, loaded from a ROS 2 params YAML file.

A file looks like ``config/transmission.yaml``::

    /**:
      ros__parameters:
        transmission:
          shafts: {axle: {section_lengths: [...], outer_diameters: [...], ...}}
          discs: {...}
          ...

Named components are mappings (ROS 2 parameters cannot hold lists of mappings), so every
shaft, disc, support, housing and wheel has a name that the DOF map and the messages reuse.
Every quantity is SI; a value outside its range is reported with the file, the key, the
unit and the allowed range, which catches the usual unit slips (mm for m, degrees for rad).
"""

import dataclasses
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import UnionType
from typing import Any, TypeVar, Union, get_args, get_origin, get_type_hints

import yaml

from rotor_sim.model.kinematics import BearingGeometry, GeometryError


class ConfigError(ValueError):
    """A configuration file or value that cannot be used; the message names file and key."""


def quantity(unit: str, low: float, high: float, doc: str,
             default: Any = dataclasses.MISSING, instead_of: str = "") -> Any:
    """A dataclass field with a unit and an allowed closed range [low, high]; a mapping may
    not give it, other than as its default (unused), together with field ``instead_of``."""
    metadata = {"unit": unit, "range": (low, high), "doc": doc, "instead_of": instead_of}
    return field(default=default, metadata=metadata)


def allowed_range(cls: type, name: str) -> tuple[float, float]:
    """The closed range [low, high] that :func:`quantity` field ``name`` of ``cls`` allows."""
    return next(f.metadata["range"] for f in dataclasses.fields(cls) if f.name == name)


def component(doc: str, default: Any = dataclasses.MISSING,
              default_factory: Any = None) -> Any:
    """A dataclass field holding a nested description (no unit)."""
    if default_factory is not None:
        return field(default_factory=default_factory, metadata={"doc": doc})
    return field(default=default, metadata={"doc": doc})


@dataclass(frozen=True, kw_only=True)
class Material:
    """Isotropic linear-elastic material."""

    young_modulus: float = quantity("Pa", 1e9, 1e12, "Young's modulus E", 2.1e11)
    shear_modulus: float = quantity("Pa", 1e8, 5e11, "shear modulus G", 8.1e10)
    density: float = quantity("kg/m^3", 100.0, 25000.0, "mass density ρ", 7850.0)


@dataclass(frozen=True, kw_only=True)
class Shaft:
    """A stepped shaft of Timoshenko beam elements along its own x axis from x = 0.

    Section i spans ``section_lengths[i]`` with outer/inner diameters; elements are no
    longer than ``max_element_length``.
    """

    section_lengths: list[float] = quantity("m", 1e-4, 20.0, "length of each section")
    outer_diameters: list[float] = quantity("m", 1e-4, 5.0, "outer diameter of each section")
    inner_diameters: list[float] = quantity("m", 0.0, 5.0, "bore of each section (0: solid)")
    max_element_length: float = quantity("m", 1e-4, 20.0, "longest finite element", 0.1)
    material: Material = component("shaft material", default_factory=Material)
    stiffness_damping: float = quantity(
        "s", 0.0, 1e-3, "stiffness-proportional (material) damping β: C = β·K_shaft", 0.0
    )
    shear_deformation: bool = component("Timoshenko shear (false: Euler-Bernoulli)", True)

    @property
    def length(self) -> float:
        """Total length, m."""
        return float(sum(self.section_lengths))


@dataclass(frozen=True, kw_only=True)
class Station:
    """A named point on a shaft."""

    shaft: str = component("name of the shaft")
    position: float = quantity("m", 0.0, 20.0, "axial position from the shaft's x = 0")


@dataclass(frozen=True, kw_only=True)
class Disc(Station):
    """Rigid disc: gear blank, wheel, motor rotor inertia."""

    mass: float = quantity("kg", 0.0, 1e5, "mass", 0.0)
    polar_inertia: float = quantity("kg*m^2", 0.0, 1e4, "polar moment of inertia I_p", 0.0)
    diametral_inertia: float = quantity("kg*m^2", 0.0, 1e4, "diametral moment I_d", 0.0)
    torsion_only: bool = component(
        "behind a flexible coupling: adds I_p to torsion only (no mass, tilt or gyroscopics)",
        False,
    )

    def __post_init__(self) -> None:
        if self.torsion_only and (self.mass or self.diametral_inertia):
            raise ConfigError("torsion_only discs take polar_inertia only (mass and "
                              "diametral_inertia must be 0)")


@dataclass(frozen=True, kw_only=True)
class RollerBearingSpec:
    """Geometry of a cylindrical roller bearing for the nonlinear time-domain contact."""

    rollers: int = quantity("1", 3, 200, "number of rollers N")
    roller_diameter: float = quantity("m", 1e-3, 0.5, "roller diameter d")
    pitch_diameter: float = quantity("m", 5e-3, 5.0, "pitch diameter D")
    contact_angle: float = quantity("rad", 0.0, 1.5, "contact angle α", 0.0)
    roller_length: float = quantity("m", 1e-3, 1.0, "effective roller length l")
    clearance: float = quantity("m", -5e-5, 1e-3, "radial clearance (negative: preload)", 0.0)
    cage_slip: float = quantity("1", 0.0, 0.1, "rms relative slip of the cage speed", 0.01)
    slip_correlation_time: float = quantity("s", 1e-4, 100.0, "correlation time of the slip",
                                            0.05)

    def __post_init__(self) -> None:
        try:  # rollers that overlap or do not fit inside the pitch circle
            BearingGeometry(self.rollers, self.roller_diameter, self.pitch_diameter,
                            self.contact_angle)
        except GeometryError as error:
            raise ConfigError(str(error)) from None


@dataclass(frozen=True, kw_only=True)
class Support(Station):
    """Linear spring-damper from a shaft station to ground or to a housing (linearised bearing)."""

    stiffness_y: float = quantity("N/m", 0.0, 1e12, "horizontal (y, along the track) stiffness")
    stiffness_z: float = quantity("N/m", 0.0, 1e12, "vertical (z) stiffness")
    damping_y: float = quantity("N*s/m", 0.0, 1e8, "horizontal (y, along the track) damping", 0.0)
    damping_z: float = quantity("N*s/m", 0.0, 1e8, "vertical (z) damping", 0.0)
    tilt_stiffness: float = quantity("N*m/rad", 0.0, 1e12, "bending-rotation stiffness", 0.0)
    torsion_stiffness: float = quantity("N*m/rad", 0.0, 1e12, "torsional stiffness", 0.0)
    housing: str = component("housing it sits in ('' = ground)", "")
    roller_bearing: RollerBearingSpec | None = component(
        "roller geometry: the time domain replaces stiffness_y/z by Hertz contacts", None
    )


@dataclass(frozen=True, kw_only=True)
class Housing:
    """A rigid housing: mass in y and z on springs to ground (the bogie frame).

    A housing whose bearings sit at more than one axial position (a gearbox) also tilts: its
    ``tilt_inertia`` about the transverse axes through the centre of its bearings. One that
    only translated would clamp the slopes of the shafts it holds against ground.
    """

    mass: float = quantity("kg", 1e-3, 1e5, "housing mass")
    tilt_inertia: float = quantity(
        "kg*m^2", 0.0, 1e5, "inertia about y and z through the centre of its bearings "
        "(needed, and only allowed, when they sit at more than one axial position)", 0.0)
    stiffness_y: float = quantity("N/m", 0.0, 1e12, "suspension stiffness, y")
    stiffness_z: float = quantity("N/m", 0.0, 1e12, "suspension stiffness, z")
    damping_y: float = quantity("N*s/m", 0.0, 1e8, "suspension damping, y", 0.0)
    damping_z: float = quantity("N*s/m", 0.0, 1e8, "suspension damping, z", 0.0)


@dataclass(frozen=True, kw_only=True)
class Gear(Disc):
    """One gear of a pair: a disc with teeth."""

    teeth: int = quantity("1", 5, 500, "number of teeth z")
    profile_shift: float = quantity("1", -1.0, 1.5, "profile shift coefficient x", 0.0)


@dataclass(frozen=True, kw_only=True)
class GearMesh:
    """Spur gear pair coupling two shafts along the line of action (seed eq. 9).

    The pinion turns about +x; the line of action is oriented for the pinion driving.
    """

    pinion: Gear = component("driving gear")
    gear: Gear = component("driven gear")
    module: float = quantity("m", 1e-4, 0.1, "normal module m")
    pressure_angle: float = quantity("rad", 0.1, 0.6, "pressure angle α (20° = 0.3491 rad)")
    face_width: float = quantity("m", 1e-3, 1.0, "face width b")
    mesh_stiffness: float = quantity("N/m", 1e6, 1e11, "mean mesh stiffness k_m")
    mesh_damping_ratio: float = quantity("1", 0.0, 0.5, "mesh damping ratio ζ_m", 0.05)
    center_line_angle: float = quantity(
        "rad", -math.pi, math.pi, "direction pinion→gear centre, from +y towards +z", 0.0
    )
    backlash: float = quantity("m", 0.0, 2e-3, "circumferential backlash along the line of action",
                               1e-4)
    poisson_ratio: float = quantity("1", 0.0, 0.5, "Poisson's ratio of the gear steel", 0.3)


@dataclass(frozen=True, kw_only=True)
class Wheel(Disc):
    """A wheel on the rail: rigid disc plus wheel-rail contact springs (seed eq. 16)."""

    radius: float = quantity("m", 0.1, 1.0, "rolling radius R")
    contact_stiffness_z: float = quantity("N/m", 0.0, 1e11, "vertical contact stiffness")
    contact_damping_z: float = quantity("N*s/m", 0.0, 1e8, "vertical contact damping", 0.0)
    contact_stiffness_y: float = quantity("N/m", 0.0, 1e11, "along-track (y) stiffness", 0.0)
    contact_damping_y: float = quantity("N*s/m", 0.0, 1e8, "along-track (y) damping", 0.0)
    rail_crown_radius: float = quantity("m", 0.05, 10.0, "rail head crown radius", 0.3)
    creep_coefficient: float = quantity(
        "N", 0.0, 1e9, "Kalker longitudinal creep coefficient f11: torsion damping f11·R²/V", 0.0
    )


@dataclass(frozen=True, kw_only=True)
class Transmission:
    """The whole rotor system: shafts and what sits on them."""

    shafts: dict[str, Shaft] = component("shafts by name")
    discs: dict[str, Disc] = component("rigid discs by name", default_factory=dict)
    supports: dict[str, Support] = component("linear supports by name", default_factory=dict)
    housings: dict[str, Housing] = component("housings by name", default_factory=dict)
    gear_meshes: dict[str, GearMesh] = component("gear pairs by name", default_factory=dict)
    wheels: dict[str, Wheel] = component("wheels by name", default_factory=dict)

    def __post_init__(self) -> None:
        for name, shaft in self.shafts.items():
            _check_sections(name, shaft)
        for group in ("discs", "supports", "wheels"):
            for name, station in getattr(self, group).items():
                self._check_station(f"{group}.{name}", station)
        for name, mesh in self.gear_meshes.items():
            for role in ("pinion", "gear"):
                gear = getattr(mesh, role)
                self._check_station(f"gear_meshes.{name}.{role}", gear)
            if mesh.pinion.shaft == mesh.gear.shaft:
                raise ConfigError(f"gear_meshes.{name}: pinion and gear on the same shaft")
        for name, support in self.supports.items():
            if support.housing and support.housing not in self.housings:
                raise ConfigError(
                    f"supports.{name}.housing = {support.housing!r}: no such housing "
                    f"(known: {sorted(self.housings)})"
                )

    def _check_station(self, key: str, station: Station) -> None:
        if station.shaft not in self.shafts:
            raise ConfigError(
                f"{key}.shaft = {station.shaft!r}: no such shaft (known: {sorted(self.shafts)})"
            )
        length = self.shafts[station.shaft].length
        if not 0.0 <= station.position <= length:
            raise ConfigError(
                f"{key}.position = {station.position} m: outside shaft {station.shaft!r} "
                f"(allowed 0 to {length:g} m)"
            )


def _check_sections(name: str, shaft: Shaft) -> None:
    n = len(shaft.section_lengths)
    for key in ("outer_diameters", "inner_diameters"):
        if len(getattr(shaft, key)) != n:
            raise ConfigError(
                f"shafts.{name}.{key}: {len(getattr(shaft, key))} values for {n} sections"
            )
    for i, (outer, inner) in enumerate(
        zip(shaft.outer_diameters, shaft.inner_diameters, strict=True)
    ):
        if inner >= outer:
            raise ConfigError(
                f"shafts.{name}.inner_diameters[{i}] = {inner} m: must be below the outer "
                f"diameter {outer} m"
            )


T = TypeVar("T")


def build(cls: type[T], raw: Any, key: str) -> T:
    """Build dataclass ``cls`` from a plain mapping, validating names, types and ranges.

    Raises:
        ConfigError: naming ``key`` (dotted path), the offending field and what is allowed.
    """
    if not isinstance(raw, dict):
        raise ConfigError(f"{key}: expected a mapping of {cls.__name__} fields, got {raw!r}")
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(raw) - set(fields))
    if unknown:
        raise ConfigError(
            f"{key}.{unknown[0]}: unknown key for {cls.__name__} (allowed: {', '.join(fields)})"
        )
    for name, value in raw.items():
        other = fields[name].metadata.get("instead_of")
        if other in raw and value != fields[name].default:
            raise ConfigError(f"{key}.{other} and {key}.{name}: give one of them")
    values = {}
    for name, f in fields.items():
        path = f"{key}.{name}"
        if name not in raw:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                unit = f.metadata.get("unit", "")
                raise ConfigError(f"{path}: missing ({f.metadata.get('doc', '')}, {unit})")
            continue
        if raw[name] is None and f.default is None:  # an optional value left unset
            values[name] = None
            continue
        values[name] = _convert(hints[name], raw[name], path, f.metadata)
    try:
        return cls(**values)
    except ConfigError as error:
        raise ConfigError(f"{key}: {error}") from None


def _convert(hint: Any, value: Any, path: str, metadata: dict) -> Any:
    origin = get_origin(hint)
    optional = [a for a in get_args(hint) if a is not type(None)]
    if origin in (Union, UnionType) and len(optional) == 1:
        return None if value is None else _convert(optional[0], value, path, metadata)
    if dataclasses.is_dataclass(hint):
        return build(hint, value, path)
    if origin is dict:
        item_type = get_args(hint)[1]
        if value is None:
            return {}
        if not isinstance(value, dict):
            raise ConfigError(f"{path}: expected a mapping of named {item_type.__name__}s")
        return {str(k): build(item_type, v, f"{path}.{k}") for k, v in value.items()}
    if origin is list:
        if not isinstance(value, list) or not value:
            raise ConfigError(f"{path}: expected a non-empty list of numbers, got {value!r}")
        item = (get_args(hint) or (float,))[0]
        return [_number(v, f"{path}[{i}]", metadata, item) for i, v in enumerate(value)]
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{path}: expected true or false, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{path}: expected a string, got {value!r}")
        return value
    return _number(value, path, metadata, hint)


def _number(value: Any, path: str, metadata: dict, kind: type) -> Any:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{path}: expected a number, got {value!r}")
    if kind is int and not float(value).is_integer():
        raise ConfigError(f"{path}: expected a whole number, got {value!r}")
    low, high = metadata.get("range", (-math.inf, math.inf))
    unit = metadata.get("unit", "")
    unit = "" if unit in ("", "1") else f" {unit}"  # "1": dimensionless

    def shown(bound: float) -> str:
        return str(int(bound)) if kind is int and math.isfinite(bound) else f"{bound:g}"

    if not math.isfinite(value) or not low <= value <= high:
        raise ConfigError(f"{path} = {value}{unit}: out of range (allowed {shown(low)} to "
                          f"{shown(high)}{unit})")
    return kind(value)


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads 2.1e11 as a float, as YAML 1.2 and ROS 2's parser do."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+][0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def as_declared(key: str, value: object, default: object) -> object:
    """A parameter's value as the type of its ``default``: a float parameter's integer as
    float, any other value as it is.

    Raises:
        ConfigError: a float parameter given something other than a number, naming the key.
    """
    if not isinstance(default, float):
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{key} = {value!r}: expected a number (like {default!r})")
    return float(value)


def parse_yaml(text: str) -> Any:
    """Parse YAML text with numbers read as ROS 2 reads them (2.1e11 is a float).

    Raises:
        yaml.YAMLError: not YAML, or a mapping with a key twice (YAML requires unique keys;
            PyYAML would keep the last silently).
    """
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _refuse_duplicate_keys(node, "", set())
        return loader.construct_document(node)
    finally:
        loader.dispose()


def _refuse_duplicate_keys(node: yaml.Node, path: str, seen: set[int]) -> None:
    """Raise ConstructorError at the second of two equal keys of a mapping in ``node``,
    naming its dotted path (counted from ``ros__parameters``, as ROS names parameters)."""
    if id(node) in seen:  # an alias of a node already checked
        return
    seen.add(id(node))
    if isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _refuse_duplicate_keys(item, f"{path}[{i}]", seen)
    elif isinstance(node, yaml.MappingNode):
        first: dict[tuple[str, str], yaml.Node] = {}
        for key, value in node.value:
            if not isinstance(key, yaml.ScalarNode) or key.tag == "tag:yaml.org,2002:merge":
                continue
            earlier = first.setdefault((key.tag, key.value), key)
            if earlier is not key:
                where = f"{path}: " if path else ""
                raise yaml.constructor.ConstructorError(
                    problem=f"{where}duplicate key {key.value!r}, first on line "
                            f"{earlier.start_mark.line + 1}",
                    problem_mark=key.start_mark)
            inner = "" if key.value == "ros__parameters" else \
                f"{path}.{key.value}" if path else key.value
            _refuse_duplicate_keys(value, inner, seen)


def _read_document(path: Path) -> dict:
    """A params YAML file's top-level mapping; ConfigError if unreadable or not YAML."""
    try:
        document = parse_yaml(path.read_text())
    except OSError as error:
        raise ConfigError(f"{path}: cannot read ({error.strerror})") from None
    except UnicodeDecodeError as error:
        raise ConfigError(f"{path}: not UTF-8 text (byte {error.start})") from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
        problem = getattr(error, "problem", None) or " ".join(str(error).split())
        raise ConfigError(f"{where}: not valid YAML ({problem})") from None
    if not isinstance(document, dict):
        raise ConfigError(f"{path}: expected '<node name>: ros__parameters:' at the top")
    return document


def read_params(path: str | Path, section: str) -> dict:
    """The ``section`` mapping of a ROS 2 params YAML file (under ``<node>: ros__parameters``).

    Raises:
        ConfigError: unreadable file, bad YAML, or no such section.
    """
    path = Path(path)
    for node_name, node in _read_document(path).items():
        params = node.get("ros__parameters") if isinstance(node, dict) else None
        if isinstance(params, dict) and section in params:
            return params[section]
        if params is None:
            raise ConfigError(f"{path}: '{node_name}' has no 'ros__parameters' mapping")
    raise ConfigError(f"{path}: no '{section}' under ros__parameters")


def section_applies(key: str, node: str) -> bool:
    """Whether a params file's section ``key`` applies to the node with fully qualified name
    ``node`` (``/ns/name``), as rcl matches them: a key without a leading '/' is in the root
    namespace, ``*`` stands for one name token and ``**`` for any number of them."""
    pattern = ""
    for token in key.strip("/").split("/"):
        if token == "**":
            pattern += "(/[^/]+)*"
        elif token == "*":
            pattern += "/[^/]+"
        else:
            pattern += "/" + re.escape(token)
    return re.fullmatch(pattern, node) is not None


def node_params(path: str | Path, name: str, namespace: str | None = None,
                default_namespace: str = "") -> tuple[str, dict[str, Any]]:
    """The sensor namespace and the parameters a params file gives node ``name``.

    The namespace is ``namespace`` if given, else the ``namespace`` key of a section meant for
    a node of that name in any namespace, else ``default_namespace`` (but the root namespace
    when only a root-namespace section, ``name`` or ``/name``, names the node). The
    parameters, by dotted ROS name (nested mappings joined with '.'), are those of every
    section that applies to ``/namespace/name`` (later sections win), without ``namespace``.

    Raises:
        ConfigError: unreadable file, bad YAML, a section without ros__parameters, or no
            section that applies to the node.
    """
    path = Path(path)
    sections = {}
    for key, node in _read_document(path).items():
        params = node.get("ros__parameters") if isinstance(node, dict) else None
        if not isinstance(params, dict):
            raise ConfigError(f"{path}: '{key}' has no 'ros__parameters' mapping")
        sections[str(key)] = dict(_flatten(params))
    if namespace is None:
        for_name = [p for k, p in sections.items()
                    if k.strip("/").rsplit("/", 1)[-1] in (name, "*", "**")]
        namespace = next((str(p["namespace"]) for p in for_name if "namespace" in p), None)
        if namespace is None:
            in_default = f"/{default_namespace.strip('/')}/{name}"
            root_only = not any(section_applies(k, in_default) for k in sections)
            namespace = "" if root_only else default_namespace
    fq_name = f"/{namespace.strip('/')}/{name}" if namespace.strip("/") else f"/{name}"
    applying = [p for k, p in sections.items() if section_applies(k, fq_name)]
    if not applying:
        raise ConfigError(f"{path}: no section applies to node {fq_name} (sections: "
                          f"{', '.join(sections) or 'none'}; '/**' applies to every node)")
    merged = {k: v for p in applying for k, v in p.items()}
    merged.pop("namespace", None)  # the commands' key, not a node parameter
    return namespace, merged


def _flatten(params: dict, prefix: str = "") -> Iterator[tuple[str, Any]]:
    for key, value in params.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from _flatten(value, f"{name}.")
        else:
            yield name, value


def load_section(cls: type[T], path: str | Path, section: str) -> T:
    """Read section ``section`` of a params YAML file as dataclass ``cls``, validated.

    Raises:
        ConfigError: with the file name and the dotted key of the first problem.
    """
    raw = read_params(path, section)
    try:
        return build(cls, raw, section)
    except ConfigError as error:
        raise ConfigError(f"{path}: {error}") from None


def load_transmission(path: str | Path) -> Transmission:
    """Read and validate a transmission description (section ``transmission``)."""
    return load_section(Transmission, path, "transmission")
