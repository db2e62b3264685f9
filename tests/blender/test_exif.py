# SPDX-License-Identifier: GPL-3.0-or-later
"""The EXIF focal length as the new camera's default (addon/exif.py and its hook in new_photo_match).

The photos are made here: JPEGs written by Blender with an EXIF APP1 segment spliced in, and a TIFF
built byte by byte, both with EXIF written by hand (TIFF structure: header, IFD0, EXIF IFD), so no
imaging library is needed. ExifRead itself comes from the wheel bundled in the extension's zip.
"""

import importlib
import math
import os
import struct
import sys

import pytest

from tests.blender.env import MODULE, ZIP

ASCII, SHORT, LONG, RATIONAL = 2, 3, 4, 5
EXIF_OFFSET = 0x8769
MAKE, MODEL = 0x010F, 0x0110
FOCAL_LENGTH, FOCAL_35MM = 0x920A, 0xA405
FOCAL_PLANE_X_RES, FOCAL_PLANE_UNIT = 0xA20E, 0xA210
DIAGONAL_35MM = math.hypot(36.0, 24.0)


# --- EXIF bytes by hand ----------------------------------------------------------------------------


def _field(e, typ, value):
    """(count, bytes) of a tag's value: ASCII str, SHORT/LONG int or tuple, RATIONAL (num, den)."""
    if typ == ASCII:
        data = value.encode("ascii") + b"\x00"
        return len(data), data
    if typ == RATIONAL:
        return 1, struct.pack(e + "II", *value)
    values = value if isinstance(value, tuple) else (value,)
    return len(values), struct.pack(e + ("H" if typ == SHORT else "I") * len(values), *values)


def _ifd(e, entries, offset):
    """An IFD at absolute offset: count, 12-byte entries, next-IFD 0, then the values over 4 bytes."""
    entries = sorted(entries)
    head, data = struct.pack(e + "H", len(entries)), b""
    data_at = offset + 2 + 12 * len(entries) + 4
    for tag, typ, value in entries:
        count, raw = _field(e, typ, value)
        if len(raw) <= 4:
            head += struct.pack(e + "HHI", tag, typ, count) + raw.ljust(4, b"\x00")
        else:
            head += struct.pack(e + "HHII", tag, typ, count, data_at + len(data))
            data += raw + b"\x00" * (len(raw) % 2)
    return head + struct.pack(e + "I", 0) + data


def tiff_bytes(ifd0, exif_ifd=(), blob=b"", endian="<"):
    """A TIFF structure: header, blob at offset 8 (pixels), IFD0 (+ ExifOffset), the EXIF IFD."""
    e = endian
    ifd0_at = 8 + len(blob) + len(blob) % 2
    ifd0 = list(ifd0)
    if exif_ifd:
        size = len(_ifd(e, [*ifd0, (EXIF_OFFSET, LONG, 0)], ifd0_at))
        ifd0.append((EXIF_OFFSET, LONG, ifd0_at + size))
    out = (b"II*\x00" if e == "<" else b"MM\x00*") + struct.pack(e + "I", ifd0_at)
    out += blob + b"\x00" * (len(blob) % 2) + _ifd(e, ifd0, ifd0_at)
    if exif_ifd:
        out += _ifd(e, list(exif_ifd), len(out))
    return out


def camera_tags(f35=None, focal=None, make="Canon", model="Canon EOS 5D", plane=None):
    """(IFD0 entries, EXIF IFD entries); focal = (num, den), plane = ((num, den) px per unit, unit)."""
    ifd0 = [(MAKE, ASCII, make), (MODEL, ASCII, model)] if make else []
    exif = []
    if f35 is not None:
        exif.append((FOCAL_35MM, SHORT, f35))
    if focal is not None:
        exif.append((FOCAL_LENGTH, RATIONAL, focal))
    if plane is not None:
        exif += [(FOCAL_PLANE_X_RES, RATIONAL, plane[0]), (FOCAL_PLANE_UNIT, SHORT, plane[1])]
    return ifd0, exif


def app1(tiff):
    """A JPEG APP1 EXIF segment holding the TIFF structure."""
    body = b"Exif\x00\x00" + tiff
    return b"\xff\xe1" + struct.pack(">H", len(body) + 2) + body


# --- photos -----------------------------------------------------------------------------------------


@pytest.fixture
def jpeg(tmp_path):
    """A factory: a JPEG of that size written by Blender, with `segment` spliced after the SOI marker
    (or after the JFIF APP0 segment with after_jfif=True); returns its path."""
    import bpy

    def make(width, height, segment=b"", name="photo.jpg", after_jfif=False):
        img = bpy.data.images.new(name, width, height)
        path = str(tmp_path / name)
        img.filepath_raw = path
        img.file_format = "JPEG"
        img.save()
        bpy.data.images.remove(img)
        with open(path, "rb") as fh:
            data = fh.read()
        assert data[:2] == b"\xff\xd8"
        at = 2
        if after_jfif:
            assert data[2:4] == b"\xff\xe0", "Blender's JPEG starts with a JFIF APP0 segment"
            at = 4 + struct.unpack(">H", data[4:6])[0]
        with open(path, "wb") as fh:
            fh.write(data[:at] + segment + data[at:])
        return path

    return make


def write_tiff(path, width, height, exif_ifd, ifd0_extra=(), pixels=None):
    """An uncompressed 8-bit RGB TIFF (grey pixels, or these bytes: rows from the top) with EXIF."""
    pixels = bytes([128]) * (width * height * 3) if pixels is None else bytes(pixels)
    ifd0 = [
        (256, LONG, width),
        (257, LONG, height),
        (258, SHORT, (8, 8, 8)),
        (259, SHORT, 1),  # no compression
        (262, SHORT, 2),  # RGB
        (273, LONG, 8),  # the strip is the blob at offset 8
        (277, SHORT, 3),
        (278, LONG, height),
        (279, LONG, len(pixels)),
        (284, SHORT, 1),
        *ifd0_extra,
    ]
    with open(path, "wb") as fh:
        fh.write(tiff_bytes(ifd0, exif_ifd, blob=pixels))
    return str(path)


def principal_distance_px(cam):
    """Blender's principal distance in pixels for sensor fit 'AUTO' (sensor width on the longer side)."""
    width, height = cam.photo_match.image.size[:]
    assert cam.data.sensor_fit == "AUTO"
    return cam.data.lens * max(width, height) / cam.data.sensor_width


def assert_defaults(cam, note=""):
    assert cam.data.lens == pytest.approx(50.0)
    assert cam.data.sensor_width == pytest.approx(36.0)
    assert cam.photo_match.focal_source == ""
    assert cam.photo_match.exif_note == note


@pytest.fixture
def exif(api):
    return importlib.import_module(MODULE + ".addon.exif")


# --- the bundled library ----------------------------------------------------------------------------


def test_exifread_comes_from_the_bundled_wheel(exif):
    import zipfile

    with zipfile.ZipFile(ZIP) as zf:
        names = zf.namelist()
    assert any(n.startswith("wheels/exifread-") and n.endswith("-py3-none-any.whl") for n in names)
    module = exif._exifread()
    assert module is not None
    # Installed by Blender from the zip into its extensions' site-packages, not from the test venv.
    extensions = os.path.join(os.environ["BLENDER_USER_RESOURCES"], "extensions")
    assert os.path.commonpath([module.__file__, extensions]) == extensions


def test_missing_library_gives_none_and_one_warning(exif, jpeg, monkeypatch, caplog):
    path = jpeg(300, 200, app1(tiff_bytes(*camera_tags(f35=28))))
    monkeypatch.setitem(sys.modules, "exifread", None)  # `import exifread` raises ImportError
    monkeypatch.setattr(exif, "_missing_reported", False)
    assert exif.camera_focal(path) is None
    assert exif.camera_focal(path) is None
    assert [r.levelname for r in caplog.records if "ExifRead" in r.getMessage()] == ["WARNING"]


# --- new_photo_match --------------------------------------------------------------------------------


@pytest.mark.parametrize("size", [(300, 200), (320, 240), (240, 320), (256, 144), (200, 200)])
@pytest.mark.parametrize("endian", ["<", ">"])
def test_35mm_equivalent_gives_the_principal_distance_on_the_diagonal(api, jpeg, size, endian):
    path = jpeg(*size, app1(tiff_bytes(*camera_tags(f35=28), endian=endian)))
    cam = api.new_photo_match(path)
    c_px = 28.0 * math.hypot(*size) / DIAGONAL_35MM
    assert principal_distance_px(cam) == pytest.approx(c_px, rel=1e-6)
    assert cam.data.sensor_width == pytest.approx(36.0)
    assert cam.photo_match.focal_source == "EXIF: 35 mm equivalent 28 mm (Canon EOS 5D)"
    if size == (300, 200):
        assert cam.data.lens == pytest.approx(28.0, rel=1e-6)  # 3:2 is the 35 mm frame's own aspect


def test_exif_after_the_jfif_segment_and_35mm_before_real_focal(api, jpeg):
    tags = camera_tags(f35=24, focal=(61, 10), make="NIKON CORPORATION", model="NIKON D7000")
    path = jpeg(320, 240, app1(tiff_bytes(*tags)), after_jfif=True)
    cam = api.new_photo_match(path)
    assert principal_distance_px(cam) == pytest.approx(24.0 * 400.0 / DIAGONAL_35MM, rel=1e-6)
    assert cam.photo_match.focal_source == "EXIF: 35 mm equivalent 24 mm (NIKON CORPORATION NIKON D7000)"


def test_real_focal_and_focal_plane_resolution_give_the_sensor(api, jpeg):
    # 300 px across a 36 mm sensor: 300 / 36 px per mm = 300 * 25.4 / 36 px per inch.
    tags = camera_tags(focal=(24, 1), plane=((300 * 254, 360), 2))
    cam = api.new_photo_match(jpeg(300, 200, app1(tiff_bytes(*tags))))
    assert cam.data.lens == pytest.approx(24.0, rel=1e-6)
    assert cam.data.sensor_width == pytest.approx(36.0, rel=1e-6)
    assert cam.photo_match.focal_source.startswith("EXIF: focal length 24 mm, sensor 36.00 mm")


def test_tiff_exif(api, tmp_path):
    path = write_tiff(tmp_path / "photo.tif", 320, 240, camera_tags(f35=35)[1])
    cam = api.new_photo_match(path)
    assert tuple(cam.photo_match.image.size) == (320, 240)
    assert principal_distance_px(cam) == pytest.approx(35.0 * 400.0 / DIAGONAL_35MM, rel=1e-6)
    assert cam.photo_match.focal_source == "EXIF: 35 mm equivalent 35 mm"


def test_no_exif_keeps_the_defaults(api, jpeg, tmp_image):
    assert_defaults(api.new_photo_match(jpeg(300, 200)))
    assert_defaults(api.new_photo_match(tmp_image(300, 200)))  # PNG


def test_real_focal_alone_keeps_the_defaults(api, jpeg):
    """A focal length in mm without the sensor's size does not give the field of view."""
    cam = api.new_photo_match(jpeg(300, 200, app1(tiff_bytes(*camera_tags(focal=(50, 1))))))
    assert_defaults(cam)


# Bad EXIF in a valid JPEG. The hand-made ones: header, IFD0 at 8 with one entry (count, tag, type,
# count, value), next-IFD pointer; "IFD loop" chains IFD0 -> IFD at 22 -> IFD0, "huge count" claims a
# 2 GiB Model string.
CORRUPT = {
    "not a TIFF header": app1(b"XX\x00\x00garbage" * 4),
    "truncated IFD": app1(tiff_bytes(*camera_tags(f35=28))[:20]),
    "entry count past the end": app1(b"II*\x00\x08\x00\x00\x00\xff\xff" + b"\x01" * 30),
    "EXIF offset past the end": app1(tiff_bytes([(MAKE, ASCII, "Canon"), (EXIF_OFFSET, LONG, 99999)])),
    "zero and empty values": app1(tiff_bytes(*camera_tags(f35=0, focal=(0, 0), plane=((0, 0), 9)))),
    "empty segment": b"\xff\xe1\x00\x08Exif\x00\x00",
    "IFD0 past the segment": app1(b"II*\x00" + struct.pack("<I", 5000)),
    "IFD loop": app1(
        b"II*\x00\x08\x00\x00\x00"
        + struct.pack("<HHHII", 1, MAKE, ASCII, 2, 0)
        + b"\x16\x00\x00\x00"
        + struct.pack("<HI", 0, 8)
    ),
    "huge count": app1(
        b"II*\x00\x08\x00\x00\x00" + struct.pack("<HHHII", 1, MODEL, ASCII, 0x7FFFFFFF, 8) + b"\x00" * 4
    ),
}


@pytest.mark.parametrize("name", CORRUPT)
def test_corrupt_exif_raises_nothing_and_keeps_the_defaults(api, exif, jpeg, capfd, name):
    path = jpeg(300, 200, CORRUPT[name])
    capfd.readouterr()
    info = exif.camera_focal(path)
    assert capfd.readouterr() == ("", "")  # nothing printed, not even ExifRead's warnings
    assert exif.lens_and_sensor(info, (300, 200)) is None
    # Tags that are there but unusable are named in the panel's note; a broken structure reads as none.
    note = (
        "EXIF ignored: FocalLength 0/0, FocalLengthIn35mmFilm 0, FocalPlaneXResolution 0/0"
        if name == "zero and empty values"
        else ""
    )
    assert_defaults(api.new_photo_match(path), note)


def test_camera_focal_reads_the_tags(exif, jpeg, tmp_path):
    tags = camera_tags(f35=28, focal=(187, 10), model="Canon EOS 5D\x00\x00", plane=((3888, 1), 3))
    assert exif.camera_focal(jpeg(300, 200, app1(tiff_bytes(*tags)))) == {
        "orientation": None,
        "exif_size": None,
        "digital_zoom": None,
        "focal_length_mm": pytest.approx(18.7),
        "focal_length_35mm": 28.0,
        "make": "Canon",
        "model": "Canon EOS 5D",
        "focal_plane_px_per_mm": pytest.approx(388.8),
        "ignored": [],
    }
    assert exif.camera_focal(str(tmp_path / "missing.jpg")) is None
    (tmp_path / "text.jpg").write_bytes(b"not an image")
    assert exif.camera_focal(str(tmp_path / "text.jpg")) is None
    assert exif.camera_focal(jpeg(30, 20)) is None


# --- lens_and_sensor --------------------------------------------------------------------------------


def _info(**kw):
    return {"focal_length_mm": None, "focal_length_35mm": None, "make": None, "model": None, **kw}


@pytest.mark.parametrize(
    "size,ratio",
    [
        ((6000, 4000), 1.0),  # 3:2: the 35 mm frame itself
        ((4000, 6000), 1.0),
        ((4000, 3000), 45.0 / DIAGONAL_35MM),  # 4:3: 36 mm * 5/4 over the 35 mm diagonal
        ((3000, 4000), 45.0 / DIAGONAL_35MM),
        ((1920, 1080), 36.0 * math.hypot(16, 9) / 16 / DIAGONAL_35MM),
        ((1000, 1000), 36.0 * math.sqrt(2.0) / DIAGONAL_35MM),
    ],
)
def test_lens_from_35mm_equivalent(exif, size, ratio):
    lens, sensor = exif.lens_and_sensor(_info(focal_length_35mm=28.0), size)
    assert sensor == 36.0
    assert lens == pytest.approx(28.0 * ratio, rel=1e-12)
    assert lens * max(size) / sensor == pytest.approx(28.0 * math.hypot(*size) / 43.2666, rel=1e-6)


def test_lens_from_focal_plane_resolution(exif):
    info = _info(focal_length_mm=24.0, focal_plane_px_per_mm=6000 / 23.5)
    assert exif.lens_and_sensor(info, (6000, 4000)) == pytest.approx((24.0, 23.5))
    assert exif.lens_and_sensor(info, (4000, 6000)) == pytest.approx((24.0, 23.5))  # longer side
    # The 35 mm equivalent wins when both are there.
    assert exif.lens_and_sensor({**info, "focal_length_35mm": 36.0}, (6000, 4000)) == (36.0, 36.0)


@pytest.mark.parametrize(
    "info,size",
    [
        (None, (600, 400)),
        ({}, (600, 400)),
        (_info(), (600, 400)),
        (_info(focal_length_mm=50.0), (600, 400)),  # no sensor size
        (_info(focal_length_35mm=28.0), (0, 400)),
        (_info(focal_length_35mm=28.0), None),
        (_info(focal_length_35mm=0.5), (600, 400)),  # under Blender's 1 mm lens
        (_info(focal_length_mm=5.0, focal_plane_px_per_mm=6000.0), (600, 400)),  # 0.1 mm sensor
    ],
)
def test_lens_and_sensor_none(exif, info, size):
    assert exif.lens_and_sensor(info, size) is None
    assert exif.describe(info, size) == ""


def test_describe(exif):
    size = (600, 400)
    assert exif.describe(_info(focal_length_35mm=28.0, make="Canon", model="Canon EOS 5D"), size) == (
        "EXIF: 35 mm equivalent 28 mm (Canon EOS 5D)"
    )
    assert exif.describe(_info(focal_length_35mm=28.0, make="SONY", model="ILCE-7M3"), size) == (
        "EXIF: 35 mm equivalent 28 mm (SONY ILCE-7M3)"
    )
    assert exif.describe(_info(focal_length_35mm=50.0), size) == "EXIF: 35 mm equivalent 50 mm"


ORIENTATION = 0x0112  # TIFF tag 274, in IFD0


@pytest.mark.parametrize(
    "value, shown", [(6, "on its side"), (8, "on its side"), (3, "upside down"), (2, "mirrored")]
)
def test_an_exif_orientation_is_said_in_the_panel_and_the_report(api, jpeg, value, shown):
    """A phone's portrait photo is stored on its side with Orientation 6: other programs turn it,
    Blender does not (checked here: the image keeps its stored size), and the user is told."""
    import bpy

    ifd0, exif_ifd = camera_tags(f35=26, make="Apple", model="iPhone 13")
    path = jpeg(400, 300, app1(tiff_bytes([*ifd0, (ORIENTATION, SHORT, value)], exif_ifd)))
    assert bpy.ops.resect.new_photo_match(filepath=path) == {"FINISHED"}
    cam = bpy.context.scene.camera
    assert tuple(cam.photo_match.image.size) == (400, 300)  # as stored, not turned
    note = cam.photo_match.orientation_note
    assert f"EXIF Orientation ({value})" in note and f"as stored ({shown})" in note, note
    # The focal length is still read, for the pixels as stored.
    assert cam.photo_match.focal_source.startswith("EXIF: 35 mm equivalent 26 mm"), (
        cam.photo_match.focal_source
    )


@pytest.mark.parametrize("value", [None, 1, 9, 0])
def test_an_upright_or_unknown_orientation_says_nothing(api, jpeg, value):
    ifd0, exif_ifd = camera_tags(f35=26)
    if value is not None:
        ifd0 = [*ifd0, (ORIENTATION, SHORT, value)]
    cam = api.new_photo_match(jpeg(400, 300, app1(tiff_bytes(ifd0, exif_ifd))))
    assert cam.photo_match.orientation_note == ""


# --- tags the camera wrote for another picture than the file's ---------------------------------------

PIXEL_X, PIXEL_Y, DIGITAL_ZOOM = 0xA002, 0xA003, 0xA404


@pytest.mark.parametrize("tag, text", [(FOCAL_35MM, "28"), (FOCAL_35MM, " 28 ")])
def test_a_focal_length_written_as_text_is_read_whole(api, jpeg, tag, text):
    """Against the standard (SHORT), some writers put the number as ASCII: before, its first digit
    (2 mm) was read."""
    ifd0, _ = camera_tags()
    cam = api.new_photo_match(jpeg(300, 200, app1(tiff_bytes(ifd0, [(tag, ASCII, text)]))))
    assert principal_distance_px(cam) == pytest.approx(28.0 * math.hypot(300, 200) / DIAGONAL_35MM, rel=1e-6)


def test_text_that_is_no_number_is_ignored_with_a_note(api, jpeg):
    ifd0, _ = camera_tags()
    cam = api.new_photo_match(jpeg(300, 200, app1(tiff_bytes(ifd0, [(FOCAL_35MM, ASCII, "28mm")]))))
    assert_defaults(cam, "EXIF ignored: FocalLengthIn35mmFilm 28mm")


def test_a_resized_copy_takes_the_sensor_from_the_size_the_camera_wrote(api, jpeg):
    """A Canon-like EXIF (no 35 mm equivalent): 35 mm lens, 5304 px per inch on the focal plane for
    the 4928 x 3264 photo the camera wrote; this file is a quarter of it, 1232 x 816. The sensor is
    4928 / 5304 in = 23.60 mm (before: 1232 / 5304 in, and a lens four times too long)."""
    ifd0, exif_ifd = camera_tags(focal=(35, 1), plane=((5304, 1), 2))
    exif_ifd += [(PIXEL_X, LONG, 4928), (PIXEL_Y, LONG, 3264)]
    cam = api.new_photo_match(jpeg(1232, 816, app1(tiff_bytes(ifd0, exif_ifd))))
    sensor = 4928 / 5304 * 25.4
    assert cam.data.sensor_width == pytest.approx(sensor, rel=1e-6)  # a float32 property
    assert principal_distance_px(cam) == pytest.approx(35.0 * 1232 / sensor, rel=1e-6)  # 1827 px
    assert cam.photo_match.focal_source.endswith(", a resized copy of 4928 x 3264 px (Canon EOS 5D)")


def test_a_resized_copy_keeps_its_35mm_equivalent(api, jpeg):
    ifd0, exif_ifd = camera_tags(f35=28)
    exif_ifd += [(PIXEL_X, LONG, 6000), (PIXEL_Y, LONG, 4000)]
    cam = api.new_photo_match(jpeg(600, 400, app1(tiff_bytes(ifd0, exif_ifd))))
    assert principal_distance_px(cam) == pytest.approx(28.0 * math.hypot(600, 400) / DIAGONAL_35MM, rel=1e-6)


@pytest.mark.parametrize("written", [(1200, 900), (900, 1200), (1600, 900)])
def test_a_crop_of_another_shape_leaves_the_focal_length_to_the_solve(api, jpeg, written):
    """The 35 mm equivalent and the focal-plane resolution describe the whole frame the camera wrote:
    a crop of another shape sees less (before: a focal length half or three quarters of the truth)."""
    ifd0, exif_ifd = camera_tags(f35=28, focal=(50, 1), plane=((5304, 1), 2))
    exif_ifd += [(PIXEL_X, SHORT, written[0]), (PIXEL_Y, SHORT, written[1])]
    cam = api.new_photo_match(jpeg(600, 400, app1(tiff_bytes(ifd0, exif_ifd))))
    assert_defaults(
        cam,
        f"EXIF ignored: the photo is 600 x 400 px, a crop of the {written[0]} x {written[1]} px the camera "
        "wrote, so its focal length is to be solved",
    )


def test_a_turned_copy_is_the_same_photo(api, jpeg):
    ifd0, exif_ifd = camera_tags(f35=28)
    exif_ifd += [(PIXEL_X, SHORT, 400), (PIXEL_Y, SHORT, 600)]  # written portrait, stored landscape
    cam = api.new_photo_match(jpeg(600, 400, app1(tiff_bytes(ifd0, exif_ifd))))
    assert cam.photo_match.focal_source == "EXIF: 35 mm equivalent 28 mm (Canon EOS 5D)"
    assert principal_distance_px(cam) == pytest.approx(28.0 * math.hypot(600, 400) / DIAGONAL_35MM, rel=1e-6)


def test_a_digital_zoom_leaves_the_focal_length_to_the_solve_and_has_its_own_lens_group(api, jpeg):
    ifd0, exif_ifd = camera_tags(focal=(50, 1), plane=((600 * 254, 360), 2), model="Canon Z1", make="Canon")
    zoomed = jpeg(
        600, 400, app1(tiff_bytes(ifd0, [*exif_ifd, (DIGITAL_ZOOM, RATIONAL, (2, 1))])), "zoomed.jpg"
    )
    plain = jpeg(600, 400, app1(tiff_bytes(ifd0, [*exif_ifd, (DIGITAL_ZOOM, RATIONAL, (0, 1))])), "plain.jpg")
    cam = api.new_photo_match(zoomed)
    assert_defaults(
        cam,
        "EXIF ignored: a digital zoom of 2 x (DigitalZoomRatio) narrows the view the focal length gives, "
        "so its focal length is to be solved",
    )
    other = api.new_photo_match(plain)  # 0: no digital zoom used (EXIF 2.32)
    assert other.data.lens == pytest.approx(50.0) and other.data.sensor_width == pytest.approx(36.0)
    assert other.photo_match.focal_source.startswith("EXIF: focal length 50 mm")
    assert cam.photo_match.lens_group == "Canon Z1 50 mm digital zoom 2x 600x400"
    assert other.photo_match.lens_group == "Canon Z1 50 mm 600x400"


def test_an_orientation_outside_ifd0_is_not_the_photos(api, jpeg):
    """Orientation is IFD0's tag (EXIF 2.32, 4.6.4): a stray one in the EXIF IFD turns nothing."""
    ifd0, exif_ifd = camera_tags(f35=26)
    path = jpeg(
        400, 300, app1(tiff_bytes([*ifd0, (ORIENTATION, SHORT, 1)], [*exif_ifd, (ORIENTATION, SHORT, 6)]))
    )
    assert api.new_photo_match(path).photo_match.orientation_note == ""


def test_a_print_resolution_is_no_sensor(api, jpeg):
    """300 px per inch on a 6000 px photo would be a 508 mm sensor (a print resolution): ignored."""
    ifd0, exif_ifd = camera_tags(focal=(50, 1), plane=((300, 1), 2))
    cam = api.new_photo_match(jpeg(6000, 4000, app1(tiff_bytes(ifd0, exif_ifd))))
    assert_defaults(cam, "EXIF ignored: the lens or sensor it gives is out of range")


def test_a_bogus_35mm_equivalent_falls_back_to_the_focal_plane_resolution(api, jpeg):
    tags = camera_tags(f35=1, focal=(24, 1), plane=((300 * 254, 360), 2))
    cam = api.new_photo_match(jpeg(300, 200, app1(tiff_bytes(*tags))))
    assert cam.data.lens == pytest.approx(24.0) and cam.data.sensor_width == pytest.approx(36.0)


def test_a_photo_replaced_on_disk_is_opened_with_its_own_pixels_and_exif(api, jpeg):
    """The file of an open photo replaced by another of another size: a new photo match shows the new
    pixels, whose EXIF it reads (before: the old pixels, the new file's focal length)."""
    first = api.new_photo_match(jpeg(600, 400, app1(tiff_bytes(*camera_tags(f35=28)))))
    path = jpeg(900, 300, app1(tiff_bytes(*camera_tags(f35=100))))  # the same name: replaced
    cam = api.new_photo_match(path)
    assert tuple(cam.photo_match.image.size) == (900, 300)
    assert principal_distance_px(cam) == pytest.approx(100.0 * math.hypot(900, 300) / DIAGONAL_35MM, rel=1e-6)
    assert first.photo_match.image == cam.photo_match.image  # one Image of the file
