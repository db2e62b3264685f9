# SPDX-License-Identifier: GPL-3.0-or-later
"""The .fspy reader: fSpy's real default project, every refusal, and damaged bytes of every kind."""

import copy
import json
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core import ResectionError
from core.formats.fspy_file import image_header, load_fspy, read_fspy

DATA = Path(__file__).resolve().parents[1] / "data" / "fspy"
DEFAULTS = DATA / "defaults.fspy"
RAW = DEFAULTS.read_bytes()


def split(raw):
    """The fixture's parts, read here independently of the reader: header, state dict, image bytes."""
    version, n_state, n_image = struct.unpack("<III", raw[4:16])
    return version, json.loads(raw[16 : 16 + n_state]), raw[16 + n_state : 16 + n_state + n_image]


VERSION, STATE, IMAGE = split(RAW)


def pack(state, image=IMAGE, version=1, text=None):
    if text is None:
        body = json.dumps(state).encode("utf-8")
    else:
        body = text if isinstance(text, bytes) else text.encode("utf-8")
    return b"fspy" + struct.pack("<III", version, len(body), len(image)) + body + image


def state():
    return copy.deepcopy(STATE)


def refused(data, *words):
    with pytest.raises(ResectionError) as info:
        read_fspy(data, name="room.fspy")
    msg = str(info.value)
    for w in words:
        assert w in msg, msg
    return msg


# --- the real file -------------------------------------------------------------------------------


def test_the_fixture_is_fspy_default_project_as_its_readme_says():
    assert RAW[:4] == b"fspy" and VERSION == 1 and len(RAW) == 48971
    assert "stuffmatic/fSpy" in (DATA / "README.md").read_text()


def test_defaults_fspy_fields_match_the_json_inside_it():
    p = load_fspy(DEFAULTS)
    base, cp, cp2 = (
        STATE["calibrationSettingsBase"],
        STATE["controlPointsStateBase"],
        STATE["controlPointsState2VP"],
    )
    assert p.version == 1
    assert p.image == IMAGE and p.image_format == "png" and p.image_size == (993, 577)
    assert p.calibration_mode == 2 and STATE["globalSettings"]["calibrationMode"] == "TwoVanishingPoints"
    assert [vp.axis for vp in p.vanishing_points] == ["x", "y"]
    assert base["firstVanishingPointAxis"] == "xPositive" and base["secondVanishingPointAxis"] == "yPositive"
    assert p.third_vanishing_point.axis == "z"  # x cross y

    def segs(vp):
        return np.array([[[q["x"], q["y"]] for q in s] for s in vp["lineSegments"]])

    assert np.array_equal(p.vanishing_points[0].segments, segs(cp["firstVanishingPoint"]))
    assert np.array_equal(p.vanishing_points[1].segments, segs(cp2["secondVanishingPoint"]))
    assert np.array_equal(p.third_vanishing_point.segments, segs(cp2["thirdVanishingPoint"]))
    assert (
        p.principal_point_mode == "centre"
        and STATE["calibrationSettings2VP"]["principalPointMode"] == "Default"
    )
    assert p.principal_point.tolist() == [0.5, 0.5]
    assert p.origin.tolist() == [cp["origin"]["x"], cp["origin"]["y"]]
    assert p.reference.axis is None and base["referenceDistanceAxis"] is None
    assert p.reference.distance == 4.0 and p.reference.unit == "Meters" and p.reference.metres_per_unit == 1.0
    assert p.reference.anchor.tolist() == [
        cp["referenceDistanceAnchor"]["x"],
        cp["referenceDistanceAnchor"]["y"],
    ]
    assert p.reference.handle_offsets.tolist() == cp["referenceDistanceHandleOffsets"]
    assert p.sensor.preset_id == "35_mm_film" and (p.sensor.width_mm, p.sensor.height_mm) == (36.0, 24.0)
    assert p.quad_mode is False and p.focal_length_mm is None and p.horizon is None
    assert p.warnings == ()


def test_pixels_are_relative_coordinates_times_the_image_size():
    p = load_fspy(DEFAULTS)
    assert p.to_pixels([[0.0, 0.0], [1.0, 1.0], [0.5, 0.25]]).tolist() == [
        [0, 0],
        [993, 577],
        [496.5, 144.25],
    ]


def test_a_project_without_image_reads_but_has_no_pixels():
    p = read_fspy(pack(state(), image=b""))
    assert p.image is None and p.image_size is None and p.image_format is None
    with pytest.raises(ResectionError, match="image size is unknown"):
        p.to_pixels([0.5, 0.5])


def test_one_vanishing_point_mode():
    s = state()
    s["globalSettings"]["calibrationMode"] = "OneVanishingPoint"
    p = read_fspy(pack(s))
    assert p.calibration_mode == 1 and len(p.vanishing_points) == 1
    assert p.focal_length_mm == 24.0 and p.horizon.tolist() == [[0.2, 0.5], [0.8, 0.5]]
    assert p.horizon_axis == "y" and p.third_vanishing_point is None


def test_quad_mode_joins_the_first_segments_endpoints():
    s = state()
    s["calibrationSettings2VP"]["quadModeEnabled"] = True
    p = read_fspy(pack(s))
    a = p.vanishing_points[0].segments
    assert np.array_equal(p.vanishing_points[1].segments, [[a[0, 0], a[1, 0]], [a[0, 1], a[1, 1]]])


def test_manual_and_third_vanishing_point_modes_and_a_reference_axis():
    s = state()
    s["calibrationSettings2VP"]["principalPointMode"] = "FromThirdVanishingPoint"
    s["calibrationSettingsBase"]["referenceDistanceAxis"] = "zPositive"
    s["calibrationSettingsBase"]["referenceDistanceUnit"] = "Feet"
    p = read_fspy(pack(s))
    assert p.principal_point_mode == "third-vanishing-point"
    assert p.reference.axis == "z" and p.reference.metres_per_unit == 0.3048
    s["calibrationSettings2VP"]["principalPointMode"] = "Manual"
    assert read_fspy(pack(s)).principal_point_mode == "manual"


def test_legacy_yards_are_read_as_feet_as_fspy_does():
    s = state()
    s["calibrationSettingsBase"]["referenceDistanceUnit"] = "Yards"
    p = read_fspy(pack(s))
    assert p.reference.unit == "Feet" and p.reference.distance == 12.0


def test_an_unknown_camera_preset_falls_back_to_the_custom_sensor_with_a_warning():
    s = state()
    s["calibrationSettingsBase"]["cameraData"]["presetId"] = "hasselblad_x9"
    p = read_fspy(pack(s))
    assert p.sensor.preset_id is None and (p.sensor.width_mm, p.sensor.height_mm) == (20.0, 10.0)
    assert "hasselblad_x9" in p.warnings[0] and "custom sensor 20 x 10 mm" in p.warnings[0]
    s["calibrationSettingsBase"]["cameraData"]["presetId"] = None
    assert read_fspy(pack(s)).warnings == ()


def test_jpeg_size_from_its_start_of_frame_header():
    # SOI, an APP0 segment, a DQT-like segment, then SOF0 (length 17, precision 8, height 3000, width 4000).
    app0 = b"\xff\xe0" + struct.pack(">H", 16) + b"JFIF\x00\x01\x01\x00\x00\x01\x00\x01\x00\x00"
    other = b"\xff\xdb" + struct.pack(">H", 4) + b"\x00\x00"
    sof = b"\xff\xc0" + struct.pack(">HBHHB", 17, 8, 3000, 4000, 3) + bytes(9)
    jpeg = b"\xff\xd8" + app0 + other + sof + b"\xff\xda\x00\x02\xff\xd9"
    assert image_header(jpeg) == ("jpeg", (4000, 3000))
    p = read_fspy(pack(state(), image=jpeg))
    assert p.image_format == "jpeg" and p.image_size == (4000, 3000)
    # Progressive (SOF2) too; a JPEG cut before its frame header has no size, and says so.
    assert image_header(jpeg.replace(b"\xff\xc0", b"\xff\xc2"))[1] == (4000, 3000)
    cut = read_fspy(pack(state(), image=jpeg[:30]))
    assert cut.image_size is None and "damaged JPEG" in cut.warnings[0]


def test_an_image_of_another_format_has_no_size_and_a_warning():
    p = read_fspy(pack(state(), image=b"GIF89a" + bytes(20)))
    assert p.image_format == "unknown" and p.image_size is None and "not a PNG or JPEG" in p.warnings[0]


# --- refusals ------------------------------------------------------------------------------------


def test_other_format_versions_are_refused():
    for v in (0, 2, 7, 2**32 - 1):
        refused(pack(state(), version=v), f"format version {v}", "only version 1")


def test_not_an_fspy_file():
    refused(b"\x89PNG\r\n\x1a\n" + bytes(40), "not an fSpy project")
    refused(b"", "truncated")
    refused(b"fsp", "truncated")
    refused(b"fspy\x01\x00", "truncated", "16-byte header")


def test_truncated_and_padded_files():
    msg = refused(RAW[:-1], "truncated")
    assert "48971" in msg and "48970" in msg
    refused(RAW[: 16 + 100], "truncated")
    refused(RAW + b"\x00", "do not add up")


def test_declared_sizes_above_the_limits_are_refused():
    header = b"fspy" + struct.pack("<III", 1, (1 << 20) + 1, 0)
    refused(header + bytes(64), "limit")
    header = b"fspy" + struct.pack("<III", 1, 10, (256 << 20) + 1)
    refused(header + bytes(64), "limit")


def test_invalid_json_and_non_object_states():
    refused(pack(None, text="{not json"), "not valid JSON")
    refused(pack(None, text=b"\xff\xfe{}"), "not UTF-8")
    refused(pack(None, text="[1, 2]"), "not a JSON object")
    refused(pack(None, text="[" * 100000 + "]" * 100000), "not valid JSON")


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity", "1e400"])
def test_non_finite_numbers_are_refused(token):
    text = json.dumps(state()).replace('"referenceDistance": 4', f'"referenceDistance": {token}')
    assert token in text
    refused(pack(None, text=text), "referenceDistance")


REQUIRED = [
    ("globalSettings",),
    ("globalSettings", "calibrationMode"),
    ("calibrationSettingsBase",),
    ("calibrationSettingsBase", "referenceDistanceAxis"),
    ("calibrationSettingsBase", "referenceDistance"),
    ("calibrationSettingsBase", "referenceDistanceUnit"),
    ("calibrationSettingsBase", "cameraData"),
    ("calibrationSettingsBase", "cameraData", "presetId"),
    ("calibrationSettingsBase", "cameraData", "customSensorWidth"),
    ("calibrationSettingsBase", "cameraData", "customSensorHeight"),
    ("calibrationSettingsBase", "firstVanishingPointAxis"),
    ("calibrationSettingsBase", "secondVanishingPointAxis"),
    ("calibrationSettings2VP",),
    ("calibrationSettings2VP", "principalPointMode"),
    ("calibrationSettings2VP", "quadModeEnabled"),
    ("controlPointsStateBase",),
    ("controlPointsStateBase", "principalPoint"),
    ("controlPointsStateBase", "origin"),
    ("controlPointsStateBase", "origin", "x"),
    ("controlPointsStateBase", "referenceDistanceAnchor"),
    ("controlPointsStateBase", "referenceDistanceHandleOffsets"),
    ("controlPointsStateBase", "firstVanishingPoint"),
    ("controlPointsStateBase", "firstVanishingPoint", "lineSegments"),
    ("controlPointsState2VP",),
    ("controlPointsState2VP", "secondVanishingPoint"),
    ("controlPointsState2VP", "thirdVanishingPoint"),
]


@pytest.mark.parametrize("path", REQUIRED, ids=".".join)
def test_every_missing_key_is_named(path):
    s = state()
    obj = s
    for key in path[:-1]:
        obj = obj[key]
    del obj[path[-1]]
    refused(pack(s), ".".join(path), "missing")


def test_one_vanishing_point_mode_needs_its_own_keys():
    for section, key in [
        ("calibrationSettings1VP", "absoluteFocalLength"),
        ("controlPointsState1VP", "horizon"),
    ]:
        s = state()
        s["globalSettings"]["calibrationMode"] = "OneVanishingPoint"
        del s[section][key]
        refused(pack(s), f"{section}.{key}", "missing")


@pytest.mark.parametrize(
    ("path", "value", "words"),
    [
        (("calibrationSettingsBase", "firstVanishingPointAxis"), "wPositive", ["not one of"]),
        (("calibrationSettingsBase", "secondVanishingPointAxis"), "xNegative", ["same axis line"]),
        (("calibrationSettingsBase", "referenceDistance"), True, ["a boolean, not a number"]),
        (("calibrationSettingsBase", "referenceDistance"), "4", ["a string, not a number"]),
        (("calibrationSettingsBase", "cameraData", "customSensorWidth"), 0, ["must be positive"]),
        (("calibrationSettingsBase", "cameraData", "presetId"), 3, ["not a preset name"]),
        (("calibrationSettings2VP", "quadModeEnabled"), 1, ["not true or false"]),
        (("controlPointsStateBase", "referenceDistanceHandleOffsets"), [1.0], ["two numbers"]),
        (("controlPointsStateBase", "origin"), [0.5, 0.5], ["not a point"]),
        (("globalSettings", "calibrationMode"), "ThreeVanishingPoints", ["not one of"]),
    ],
)
def test_wrong_values_are_named(path, value, words):
    s = state()
    obj = s
    for key in path[:-1]:
        obj = obj[key]
    obj[path[-1]] = value
    refused(pack(s), ".".join(path), *words)


def test_a_positive_reference_distance_is_needed_when_an_axis_is_set():
    s = state()
    s["calibrationSettingsBase"]["referenceDistanceAxis"] = "xPositive"
    s["calibrationSettingsBase"]["referenceDistance"] = 0
    refused(pack(s), "referenceDistance", "positive")


def test_a_missing_file_is_one_clear_error(tmp_path):
    with pytest.raises(ResectionError, match="cannot read the fSpy project"):
        load_fspy(tmp_path / "nope.fspy")


# --- damaged bytes: always ResectionError, never another exception --------------------------------


def outcome(data):
    try:
        read_fspy(data)
    except ResectionError as exc:
        assert str(exc)
        return "refused"
    return "read"


@given(st.binary(max_size=200))
def test_random_bytes_are_refused(data):
    assert outcome(data) == "refused"


@given(st.binary(max_size=200))
def test_random_bytes_after_the_magic_are_refused(data):
    assert outcome(b"fspy" + data) == "refused"


@given(st.integers(0, len(RAW) - 1))
def test_every_truncation_is_refused(n):
    assert outcome(RAW[:n]) == "refused"


@given(st.lists(st.tuples(st.integers(0, 16 + 1700), st.integers(0, 255)), min_size=1, max_size=8))
@settings(suppress_health_check=[HealthCheck.too_slow])
def test_corrupted_header_or_state_never_crashes(changes):
    data = bytearray(RAW)
    for i, b in changes:
        data[i] = b
    assert outcome(bytes(data)) in ("refused", "read")


def json_values():
    return st.recursive(
        st.none()
        | st.booleans()
        | st.integers(-(10**30), 10**30)
        | st.floats(allow_nan=False, allow_infinity=False)
        | st.text(max_size=10),
        lambda children: (
            st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=8), children, max_size=3)
        ),
        max_leaves=10,
    )


def leaf_paths(obj, path=()):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from leaf_paths(v, (*path, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from leaf_paths(v, (*path, i))
    yield path


PATHS = [p for p in leaf_paths(STATE) if p]


@given(st.sampled_from(PATHS), json_values())
def test_any_value_anywhere_in_the_state_is_read_or_refused_cleanly(path, value):
    s = state()
    obj = s
    for key in path[:-1]:
        obj = obj[key]
    obj[path[-1]] = value
    assert outcome(pack(s)) in ("refused", "read")


@given(st.sampled_from(PATHS))
def test_deleting_any_key_is_read_or_refused_cleanly(path):
    s = state()
    obj = s
    for key in path[:-1]:
        obj = obj[key]
    del obj[path[-1]]
    assert outcome(pack(s)) in ("refused", "read")


@given(st.binary(max_size=64))
def test_any_image_bytes_are_read(image):
    p = read_fspy(pack(state(), image=image))
    assert p.image_size is None or (p.image_size[0] > 0 and p.image_size[1] > 0)
