"""Property test: damaged vehicle YAML files and map CSVs give a Vehicle or an InputError, nothing else."""

from __future__ import annotations

import pathlib
import shutil
import tempfile

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emsbench.errors import InputError
from emsbench.vehicle import Vehicle, builtin_vehicle_path, load_vehicle

DATA_DIR = builtin_vehicle_path("spa_t8").parent
YAML_LINES = (DATA_DIR / "spa_t8.yaml").read_text().splitlines()
SMALL_MAPS = [
    "engine_T8like_VEP4_2p0L_235kW_full_load_curve.csv",
    "motor_CISG_34kW_150Nm_scaled_from_MC_PM49_torque_limits_DERIVED.csv",
    "motor_ERAD_65kW_240Nm_scaled_from_MC_PM49_torque_limits_DERIVED.csv",
    "motor_ERAD_65kW_240Nm_scaled_from_MC_PM49_eff_map_DERIVED.csv",
    "battery_T8like_96s_9p2kWh_pack_25C_DERIVED.csv",
]
KEYS = sorted({line.split(":")[0].strip() for line in YAML_LINES if ":" in line and not line.startswith("#")})

odd_value = st.sampled_from([
    "", "~", "null", "true", "no", ".nan", ".inf", "-.inf", "0", "-1", "1e400", "1e3", "-0.0", "2020-13-45",
    "2020-01-01", "0x1F", "0o17", "1_000", "'5'", "[1, 2]", "[]", "{}", "{a: 1}", "*x", "&a 1", "!!binary xx",
    "!!python/object:os.system {}", "!!bool maybe", "!!timestamp now", "!!int abc", "!!float x", ":", "- a",
    "[", "{", "'", '"', "|", ">", "%YAML 1.1", "---", "...", "\t", "?", "!!set {a}", "<<: *a", "@", "`",
    "{file: maps/nope.csv}", "{file: ../maps/x.csv, speed_rpm: a, torque_nm: b, fuel_rate_gps: c}",
    "{file: /dev/null, speed_rpm: speed_rpm, torque_nm: torque_Nm, fuel_rate_gps: fuel_rate_g_s}",
    "{file: maps, speed_rpm: speed_rpm, torque_nm: torque_Nm, fuel_rate_gps: fuel_rate_g_s}",
])
value = st.one_of(
    odd_value,
    st.integers(-10**6, 10**6).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(max_size=20),
)
key = st.one_of(st.sampled_from(KEYS), st.text(max_size=12))
cell = st.one_of(
    st.sampled_from(["", "nan", "inf", "-inf", "1e400", "abc", "-0", "0", "-1e9", "1e9", '"3"', "#", ",", " "]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-100000, 100000).map(str),
    st.text(max_size=8),
)


@st.composite
def mutated_lines(draw, lines: list[str], token) -> list[str]:
    """Apply 1-4 random edits to `lines`: delete, duplicate, swap, re-indent, replace or insert text."""
    lines = list(lines)
    for _ in range(draw(st.integers(1, 4))):
        if not lines:
            lines.append(draw(st.text(max_size=30)))
            continue
        i = draw(st.integers(0, len(lines) - 1))
        op = draw(st.integers(0, 7))
        if op == 0:
            del lines[i]
        elif op == 1:
            lines.insert(i, lines[i])
        elif op == 2:
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == 3:
            lines[i] = " " * draw(st.integers(0, 5)) + lines[i].lstrip()
        elif op == 4:
            lines.insert(i, draw(st.text(max_size=40)))
        elif op == 5:  # change the value of a "key: value" line or a CSV cell
            sep = ":" if ":" in lines[i] else ","
            head, _, tail = lines[i].partition(sep)
            parts = tail.split(",") if sep == "," else [tail]
            parts[draw(st.integers(0, len(parts) - 1))] = draw(token)
            lines[i] = head + sep + (",".join(parts) if sep == "," else " " + parts[0])
        elif op == 6:  # change the key / first field
            sep = ":" if ":" in lines[i] else ","
            head, s, tail = lines[i].partition(sep)
            indent = head[: len(head) - len(head.lstrip())]
            lines[i] = indent + draw(key) + s + tail
        else:  # junk inside a line
            k = draw(st.integers(0, len(lines[i])))
            lines[i] = lines[i][:k] + draw(st.text(max_size=10)) + lines[i][k:]
    return lines


@st.composite
def damaged_vehicle(draw) -> tuple[bytes, str | None, bytes | None]:
    """(YAML bytes, name of a damaged map file or None, its bytes)."""
    target = draw(st.sampled_from(["yaml", "yaml", "csv", "both", "bytes"]))
    yaml_lines = YAML_LINES
    map_name = map_bytes = None
    if target in ("yaml", "both"):
        yaml_lines = draw(mutated_lines(YAML_LINES, value))
    yaml_bytes = "\n".join(yaml_lines).encode("utf-8", "surrogatepass")
    if target == "bytes":  # raw byte damage (invalid UTF-8, control characters)
        k = draw(st.integers(0, len(yaml_bytes)))
        yaml_bytes = yaml_bytes[:k] + draw(st.binary(min_size=1, max_size=8)) + yaml_bytes[k:]
    if target in ("csv", "both"):
        map_name = draw(st.sampled_from(SMALL_MAPS))
        csv_lines = (DATA_DIR / "maps" / map_name).read_text().splitlines()
        if draw(st.booleans()):
            csv_lines = csv_lines[: draw(st.integers(0, len(csv_lines)))]
        map_bytes = "\n".join(draw(mutated_lines(csv_lines, cell))).encode("utf-8", "surrogatepass")
    return yaml_bytes, map_name, map_bytes


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(damaged_vehicle())
def test_damaged_files_give_vehicle_or_input_error(case):
    yaml_bytes, map_name, map_bytes = case
    folder = pathlib.Path(tempfile.mkdtemp())
    try:
        shutil.copytree(DATA_DIR / "maps", folder / "maps")
        if map_name is not None:
            (folder / "maps" / map_name).write_bytes(map_bytes)
        path = folder / "spa_t8.yaml"
        path.write_bytes(yaml_bytes)
        try:
            result = load_vehicle(path)
        except InputError as exc:
            assert str(exc)
        else:
            assert isinstance(result, Vehicle)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
