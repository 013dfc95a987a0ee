"""A vehicle is a file: TOML (`tomllib`), one section per group of `plant.params.Params`, one key per field.

`--vehicle NAME|FILE`: a name of `plant/data/vehicles/NAME.toml` (shipped), or a path (it ends in `.toml` or
holds a `/`).  Every key is required and no other is allowed; numbers are finite, integers where the field is
one; each value obeys its field's rule (`plant.params`, printed by `schema_markdown`) and the rules between
fields below (`_cross_checks`).  A file that breaks one is refused with one line naming the file, the key and the
rule (`VehicleFileError`).  A vehicle's hash is that of its resolved values (comments and layout do not count).
"""

from __future__ import annotations

import itertools
import json
import math
import re
import tomllib
from dataclasses import MISSING, dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from plant import motor_map
from plant import params as pp
from plant.motor_map import SPEED_STEP_RPM
from plant.user_files import RefusedFileError, read_regular

SCHEMA = 2
MAX_FILE_BYTES = 1 << 20  # a vehicle file is a few kB: beyond this it is not one
# schema 1 had no [driveline] driven_axles, motors_per_axle: its one layout, a motor in each wheel, read as such
SCHEMA_1_DRIVELINE = {"driven_axles": "both", "motors_per_axle": 2}
NAME = re.compile(r"[a-z0-9][a-z0-9_-]{0,39}")
_SCHEMA_1_AS = ", ".join(f"{k} = {json.dumps(v)}" for k, v in SCHEMA_1_DRIVELINE.items())
TOP_KEYS = {"schema": f"the file format's version, {SCHEMA} (1, before [driveline] {' and '.join(SCHEMA_1_DRIVELINE)}, "
                      f"is read too, as {_SCHEMA_1_AS})",
            "name": "the vehicle's name, [a-z0-9_-], 1-40 characters",
            "description": "one line of text (optional)"}  # fmt: skip


class VehicleFileError(ValueError):
    """A vehicle file that cannot be used; the message is one line naming the file, the key and the rule."""


@dataclass(frozen=True)
class VehicleSpec:
    """A vehicle as loaded: its name, one line of description, where it came from, and its parameters."""

    name: str
    description: str
    source: str  # the file's path, or "shipped:NAME"
    params: pp.Params

    @property
    def sha(self) -> str:
        return self.params.sha


def shipped_names() -> list[str]:
    folder = resources.files("plant.data") / "vehicles"
    return sorted(p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml"))


def is_path(ref: str) -> bool:
    return ref.endswith(".toml") or "/" in ref


def load(ref: str | Path) -> VehicleSpec:
    """`--vehicle`'s value: a shipped name or a file's path."""
    text_ref = str(ref)
    if isinstance(ref, Path) or is_path(text_ref):
        path = Path(ref)
        try:
            data = read_regular(path, MAX_FILE_BYTES, "a vehicle file")
        except FileNotFoundError:
            raise VehicleFileError(f"vehicle file not found: {path}") from None
        except RefusedFileError as exc:
            raise VehicleFileError(f"vehicle file {path}: {exc}") from None
        except OSError as exc:
            raise VehicleFileError(f"cannot read vehicle file {path}: {exc.strerror}") from None
        return parse(data, str(path), path.parent)
    if text_ref not in shipped_names():
        raise VehicleFileError(
            f"unknown vehicle '{text_ref}' (shipped: {', '.join(shipped_names())}; a file's path ends in .toml)"
        )
    folder = Path(str(resources.files("plant.data") / "vehicles"))
    return parse((folder / f"{text_ref}.toml").read_bytes(), f"shipped:{text_ref}", folder)


def shipped_params(name: str) -> pp.Params:
    return load(name).params


def parse(data: bytes, where: str, folder: Path | None = None) -> VehicleSpec:
    """The vehicle in a file's bytes; `where` names it in messages, `folder` is where its motor tables are."""
    if data.startswith(b"\xef\xbb\xbf"):
        raise VehicleFileError(f"{where}: starts with a byte-order mark (TOML is UTF-8 without one)")
    try:
        doc = tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise VehicleFileError(f"{where}: not UTF-8 text (byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise VehicleFileError(f"{where}: not TOML: {exc}") from None
    unknown = sorted(set(doc) - set(TOP_KEYS) - set(pp.SECTIONS))
    if unknown:
        known = ", ".join([*TOP_KEYS, *(f"[{s}]" for s in pp.SECTIONS)])
        raise VehicleFileError(f"{where}: {unknown[0]}: unknown key (known: {known})")
    schema = doc.get("schema")
    if type(schema) is not int or schema not in (1, SCHEMA):  # not a bool, nor 1.0
        raise VehicleFileError(
            f"{where}: schema: must be {SCHEMA} (this file format's version; 1 is read too), got {schema!r}"
        )
    if schema == 1 and isinstance(doc.get("driveline"), dict):
        given = sorted(set(SCHEMA_1_DRIVELINE) & set(doc["driveline"]))
        if given:
            raise VehicleFileError(f"{where}: [driveline] {given[0]}: new in schema {SCHEMA}: say schema = {SCHEMA}")
        doc["driveline"] |= SCHEMA_1_DRIVELINE
    name = doc.get("name")
    if not (isinstance(name, str) and NAME.fullmatch(name)):
        raise VehicleFileError(f"{where}: name: must be {TOP_KEYS['name']}, got {name!r}")
    description = doc.get("description", "")
    if not isinstance(description, str) or "\n" in description:
        raise VehicleFileError(f"{where}: description: must be one line of text")
    groups = {}
    for section, cls in pp.SECTIONS.items():
        table = doc.get(section)
        if not isinstance(table, dict):
            raise VehicleFileError(f"{where}: [{section}]: missing section")
        groups[section] = (
            _motor(table, where, folder or Path.cwd()) if section == "motor"
            else cls(**_values(table, cls, f"{where}: [{section}]"))
        )  # fmt: skip
    params = pp.Params(name, **groups)
    _cross_checks(params, where)
    return VehicleSpec(name, description, where, params)


def _motor(table: dict[str, Any], where: str, folder: Path) -> pp.Motor | pp.MappedMotor:
    """[motor]: `model` names the kind (dq parameters, or measured tables read from the files it names)."""
    model = table.get("model")
    if model not in pp.MOTOR_MODELS:
        raise VehicleFileError(f"{where}: [motor] model: must be one of {', '.join(pp.MOTOR_MODELS)}, got {model!r}")
    cls = pp.MOTOR_MODELS[model]
    values = _values({k: v for k, v in table.items() if k != "model"}, cls, f"{where}: [motor]", ("model",))
    if cls is pp.Motor:
        return pp.Motor(**values)
    try:
        tables = motor_map.read(folder / values["loss_map_csv"], folder / values["envelope_csv"],
                                values["max_speed_rpm"])  # fmt: skip
    except motor_map.MotorMapError as exc:
        raise VehicleFileError(f"{where}: [motor]: {exc}") from None
    return pp.MappedMotor(**values, table=tables)


def settable(cls: type) -> list:
    """The fields a file sets (not those its tables fill)."""
    return [f for f in fields(cls) if not f.metadata.get("loaded")]


def _values(table: dict[str, Any], cls: type, where: str, also: tuple[str, ...] = ()) -> dict[str, Any]:
    names = [f.name for f in settable(cls)]
    for key in table:
        if key not in names:
            raise VehicleFileError(f"{where} {key}: unknown key (known: {', '.join([*also, *names])})")
    out = {}
    for f in settable(cls):
        if f.name not in table:
            raise VehicleFileError(f"{where} {f.name}: missing ({_describe(f)})")
        out[f.name] = _value(table[f.name], f, f"{where} {f.name}")
    return out


def _describe(f) -> str:
    unit = f" in {f.metadata['unit']}" if f.metadata["unit"] else ""
    return f"{f.metadata['doc']}{unit}, {f.metadata['rule'].text}"


def _value(raw: Any, f, where: str) -> Any:
    rule: pp.Rule = f.metadata["rule"]
    if f.type in ("tuple[float, ...]",):
        if not isinstance(raw, list) or not raw:
            raise VehicleFileError(f"{where}: must be an array of numbers, got {_shown(raw)}")
        return tuple(_number(x, rule, f"{where}[{i}]") for i, x in enumerate(raw))
    if f.type in ("str", "bool"):
        if not isinstance(raw, str if f.type == "str" else bool) or not rule.ok(raw):
            raise VehicleFileError(f"{where}: must be {rule.text}, got {_shown(raw)}")
        return raw
    if f.type == "int":
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise VehicleFileError(f"{where}: must be a whole number, got {_shown(raw)}")
        if not rule.ok(raw):
            raise VehicleFileError(f"{where}: must be {rule.text}, got {raw}")
        return raw
    return _number(raw, rule, where)


def _number(raw: Any, rule: pp.Rule, where: str) -> float:
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        raise VehicleFileError(f"{where}: must be a number, got {_shown(raw)}")
    value = float(raw)
    if not math.isfinite(value):
        raise VehicleFileError(f"{where}: must be finite, got {raw}")
    if not rule.ok(value):
        raise VehicleFileError(f"{where}: must be {rule.text}, got {raw}")
    return value


def _shown(raw: Any) -> str:
    kind = {str: "text", bool: "a boolean", list: "an array", dict: "a table"}.get(type(raw), type(raw).__name__)
    return f"{kind} {json.dumps(raw, default=str)[:40]}"


def _cross_checks(p: pp.Params, where: str) -> None:
    """The rules between fields; the first one broken is refused."""
    v, b = p.vehicle, p.battery

    def refuse(key: str, rule: str) -> None:
        raise VehicleFileError(f"{where}: {key}: {rule}")

    if isinstance(p.motor, pp.MappedMotor) and p.motor.includes_inverter and p.driveline.inverter_efficiency != 1:
        refuse("[driveline] inverter_efficiency", "must be 1 when the motor's map includes the inverter")
    top = p.motor.max_speed_rpm
    if top < 2 * SPEED_STEP_RPM or top % SPEED_STEP_RPM:
        refuse("[motor] max_speed_rpm", f"must be a multiple of the loss map's {SPEED_STEP_RPM:g} rpm step, at least "
               f"{2 * SPEED_STEP_RPM:g} (the map's last node is the motor's top), got {top:g}")  # fmt: skip
    if v.curb_mass_kg > v.mass_kg:
        refuse("[vehicle] curb_mass_kg", f"must be at most mass_kg ({v.mass_kg:g}), got {v.curb_mass_kg:g}")
    if len(b.ocv_soc) != len(b.ocv_v) or len(b.ocv_soc) < 2:
        refuse("[battery] ocv_v", f"must have one voltage per ocv_soc node (at least 2), got {len(b.ocv_v)} for "
               f"{len(b.ocv_soc)}")  # fmt: skip
    if (
        b.ocv_soc[0] != 0.0
        or b.ocv_soc[-1] != 1.0
        or any(x >= y for x, y in itertools.pairwise(b.ocv_soc))
    ):
        refuse("[battery] ocv_soc", "must increase strictly from 0 to 1")
    if any(x > y for x, y in itertools.pairwise(b.ocv_v)):
        refuse("[battery] ocv_v", "must not decrease with SOC")
    if not b.min_voltage_v < b.max_voltage_v:
        refuse("[battery] max_voltage_v", f"must be above min_voltage_v ({b.min_voltage_v:g} V)")
    if not b.min_voltage_v <= b.nominal_voltage_v <= b.max_voltage_v:
        refuse("[battery] nominal_voltage_v", f"must be within min_voltage_v..max_voltage_v ({b.min_voltage_v:g}.."
               f"{b.max_voltage_v:g} V), got {b.nominal_voltage_v:g}")  # fmt: skip
    if not b.soc_floor + b.soc_derate_band < b.soc_ceiling - b.soc_derate_band:
        refuse("[battery] soc_ceiling", "must leave room above soc_floor for both derate bands "
               f"(floor {b.soc_floor:g} + 2 x band {b.soc_derate_band:g} < ceiling {b.soc_ceiling:g})")  # fmt: skip
    # the OCV table is piecewise linear, held flat outside (as `plant.battery.ocv_v`, here without its kernels)
    ocv_floor, ocv_ceiling = (float(np.interp(soc, b.ocv_soc, b.ocv_v)) for soc in (b.soc_floor, b.soc_ceiling))
    if not ocv_floor > b.min_voltage_v:
        refuse("[battery] min_voltage_v", f"must be below the OCV at soc_floor ({ocv_floor:g} V): the pack could "
               "not discharge")  # fmt: skip
    if not ocv_ceiling < b.max_voltage_v:
        refuse("[battery] max_voltage_v", f"must be above the OCV at soc_ceiling ({ocv_ceiling:g} V): the pack "
               "could not charge")  # fmt: skip
    _check_auxiliary(p, ocv_floor, where)


def _check_auxiliary(p: pp.Params, ocv_v: float, where: str) -> None:
    """The pack carries the auxiliary load alone at its SOC floor: within its current limit and above its lowest
    voltage (Eq. 25: P = (V_oc - R I) I)."""
    b, aux_w = p.battery, p.auxiliary.power_w
    r = b.internal_resistance_ohm
    disc = ocv_v * ocv_v - 4.0 * r * aux_w
    current = (ocv_v - math.sqrt(disc)) / (2.0 * r) if disc >= 0 else math.inf
    if current > b.max_discharge_current_a or ocv_v - r * current < b.min_voltage_v:
        raise VehicleFileError(
            f"{where}: [auxiliary] power_w: {aux_w:g} W is more than the pack can carry at its SOC floor "
            f"({b.soc_floor:g}, OCV {ocv_v:g} V) within {b.max_discharge_current_a:g} A and {b.min_voltage_v:g} V"
        )


def schema_markdown() -> str:
    """The vehicle file's schema, from `plant.params` (the README's and `vehicle schema`'s text)."""
    lines = [
        f"Vehicle file, schema {SCHEMA}: TOML; every key below is required (but `description`), no other is "
        "allowed; numbers finite.",
        "",
        "| key | unit | rule | meaning |",
        "|---|---|---|---|",
    ]
    lines += [f"| `{k}` | | | {doc} |" for k, doc in TOP_KEYS.items()]
    groups = [(f"[{s}]", c) for s, c in pp.SECTIONS.items() if s != "motor"]
    groups[2:2] = [(f'[motor] model = "{m}"', c) for m, c in pp.MOTOR_MODELS.items()]
    for title, cls in groups:
        lines.append(f"| **{title}** | | | {cls.__doc__.splitlines()[0]} |")
        if title.startswith("[motor]"):
            lines.append(f"| `model` | | {', '.join(pp.MOTOR_MODELS)} | which of the two the section gives |")
        for f in settable(cls):
            assert f.default is MISSING
            m = f.metadata
            rule = m["rule"].text + (", whole number" if f.type == "int" else "")
            rule += ", each; an array" if f.type.startswith("tuple") else ""
            lines.append(f"| `{f.name}` | {m['unit']} | {rule} | {m['doc']} |")
    lines += ["", "Between keys:", ""]
    lines += [f"- {rule}" for rule in CROSS_RULES]
    return "\n".join(lines) + "\n"


CROSS_RULES = (
    "`[motor] max_speed_rpm` a multiple of 50 rpm (the loss map's step; its last node is the top), at least 100",
    "`curb_mass_kg` <= `mass_kg`",
    "`[driveline] inverter_efficiency` = 1 when `[motor] includes_inverter` (the map's loss has the inverter's)",
    "`ocv_soc` increases strictly from 0 to 1; `ocv_v` has one value per node and does not decrease",
    "`min_voltage_v` < `max_voltage_v`, and `min_voltage_v` <= `nominal_voltage_v` <= `max_voltage_v`",
    "`soc_floor` + `soc_derate_band` < `soc_ceiling` - `soc_derate_band`",
    "the OCV at `soc_floor` is above `min_voltage_v`, the OCV at `soc_ceiling` below `max_voltage_v`",
    "the pack carries `[auxiliary] power_w` alone at `soc_floor` within `max_discharge_current_a` and "
    "`min_voltage_v` (Eq. 25)",
)


def derived_figures(p: pp.Params) -> dict[str, dict[str, Any]]:
    """What follows from the values (`vehicle show`): the wheel's rolling radius, the top speed at the motor's top,
    the peak torques and power at the pack's nominal voltage (the loss map's), the pack's energy and capacity, the
    steps of its wire (`plant.wire_fit.scales`)."""
    from plant import wire_fit
    from plant.maps import default_map, peak_wheel_torque_nm

    v, d, m, b = p.vehicle, p.driveline, p.motor, p.battery
    speeds = np.linspace(0.0, m.max_speed_rpm, 89)
    lm = default_map(p)
    limit_nm = lm.torque_limits_nm(speeds, b.nominal_voltage_v)[0]
    peak_kw = float(np.max(limit_nm * speeds * math.pi / 30.0)) / 1e3
    motors = f"{d.motors} motor{'s' if d.motors > 1 else ''}"
    figures = (
        ("gear_ratio", "gear ratio", d.gear_ratio, ""),
        ("wheel_radius_m", "rolling radius", v.wheel_radius_m, "m"),
        ("top_speed_kmh", "top speed (motor's top)", m.max_speed_rpm / p.motor_rpm_per_ms * 3.6, "km/h"),
        ("motor_rpm_per_kmh", "motor speed per km/h", p.motor_rpm_per_ms / 3.6, "rpm"),
        ("peak_motor_torque_nm", f"peak motor torque at {b.nominal_voltage_v:g} V", float(limit_nm[0]), "Nm"),
        ("peak_motor_power_kw", f"peak motor power at {b.nominal_voltage_v:g} V", peak_kw, "kW"),
        ("peak_wheel_torque_nm", f"peak wheel torque, {motors}", peak_wheel_torque_nm(p, lm), "Nm"),
        ("pack_energy_kwh", "pack energy", b.energy_kwh, "kWh"),
        ("pack_mean_ocv_v", "pack mean OCV", b.mean_ocv_v, "V"),
        ("pack_capacity_ah", "pack capacity", b.capacity_as / 3600.0, "Ah"),
    )  # fmt: skip
    out = {key: {"what": what, "value": value, "unit": unit} for key, what, value, unit in figures}
    try:
        wire = f"wire: shuttle.dbc with {wire_fit.scales(p, lm).describe()}"
    except wire_fit.WireFitError as exc:
        wire = f"wire: none carries it ({exc})"
    out["wire"] = {"what": wire, "value": None, "unit": ""}
    if isinstance(m, pp.MappedMotor) and len(m.table.vdc_v) == 1:
        what = f"map measured at one voltage, {m.table.vdc_v[0]:g} V: vdclink is vnorm"
        out["map_voltages"] = {"what": what, "value": None, "unit": ""}
    if d.driven_axles != "both":
        what = f"{d.driven_axles} axle driven only: no front/rear split, the strategies refuse it"
        out["split"] = {"what": what, "value": None, "unit": ""}
    return out
