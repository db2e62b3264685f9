# SPDX-License-Identifier: GPL-3.0-or-later
"""Blender's camera model in pixels: lens, sensor, sensor fit and shift <-> principal distance and point.

Blender maps the sensor onto the render frame along one dimension, the "fit" dimension: the larger
one for sensor fit 'AUTO' (using sensor_width), the width for 'HORIZONTAL' (sensor_width) and the
height for 'VERTICAL' (sensor_height). With `frame` the fit dimension in pixels:

    principal distance (px) = lens / sensor size * frame
    shift_x = (width / 2 - u0) / frame,   shift_y = (v0 - height / 2) / frame

where (u0, v0) is the principal point in pixels, top-left origin, v down (the core's "px"). Pure
Python (no bpy), so it is tested without Blender.
"""


def fit_dimension(sensor_fit, width, height):
    """'HORIZONTAL' or 'VERTICAL': the frame dimension the sensor is mapped onto."""
    if sensor_fit == "AUTO":
        return "HORIZONTAL" if width >= height else "VERTICAL"
    return sensor_fit


def _sensor_and_frame(sensor_fit, sensor_width, sensor_height, width, height):
    fit = fit_dimension(sensor_fit, width, height)
    # 'AUTO' maps sensor_width onto the larger dimension, whichever it is.
    sensor = sensor_height if sensor_fit == "VERTICAL" else sensor_width
    frame = width if fit == "HORIZONTAL" else height
    return sensor, frame


def principal_distance_px(lens, sensor_fit, sensor_width, sensor_height, width, height):
    """The principal distance in pixels of a Blender camera on a width x height frame."""
    sensor, frame = _sensor_and_frame(sensor_fit, sensor_width, sensor_height, width, height)
    return lens / sensor * frame


def lens_from_principal_distance(c_px, sensor_fit, sensor_width, sensor_height, width, height):
    """The lens (mm) that gives principal distance c_px (pixels) with the camera's sensor."""
    sensor, frame = _sensor_and_frame(sensor_fit, sensor_width, sensor_height, width, height)
    return c_px * sensor / frame


def principal_point_px(shift_x, shift_y, sensor_fit, width, height):
    """(u0, v0) in pixels (top-left origin, v down) from Blender's shift."""
    frame = width if fit_dimension(sensor_fit, width, height) == "HORIZONTAL" else height
    return width / 2.0 - shift_x * frame, height / 2.0 + shift_y * frame


def shift_from_principal_point(u0, v0, sensor_fit, width, height):
    """Blender's (shift_x, shift_y) that put the principal point at (u0, v0) pixels."""
    frame = width if fit_dimension(sensor_fit, width, height) == "HORIZONTAL" else height
    return (width / 2.0 - u0) / frame, (v0 - height / 2.0) / frame


def fit_lens(c_px, sensor_fit, sensor_width, sensor_height, width, height, minimum=1.0):
    """(lens, sensor_width, sensor_height, note) giving principal distance c_px within Blender's limits.

    Blender clamps Camera.lens and the sensor size at `minimum` (1 mm), silently. When the lens that
    gives c_px with the camera's sensor falls below it, the sensor is enlarged by the same factor
    (only the ratio lens / sensor counts), and `note` says so; otherwise note is None. Raises
    ValueError when no lens and sensor within the limits give c_px (a field of view near 180 deg).
    """
    lens = lens_from_principal_distance(c_px, sensor_fit, sensor_width, sensor_height, width, height)
    if lens >= minimum:
        return lens, sensor_width, sensor_height, None
    factor = minimum / lens
    sensor_width, sensor_height = sensor_width * factor, sensor_height * factor
    lens = lens_from_principal_distance(c_px, sensor_fit, sensor_width, sensor_height, width, height)
    if not lens >= minimum * (1.0 - 1e-9):
        raise ValueError(f"the focal length of {c_px:g} px cannot be shown by a Blender camera")
    return (
        max(lens, minimum),
        sensor_width,
        sensor_height,
        f"the solved focal length is under Blender's {minimum:g} mm lens limit with this sensor: the "
        f"sensor is enlarged to {sensor_width:.2f} x {sensor_height:.2f} mm and the lens set to "
        f"{max(lens, minimum):.3f} mm (the same field of view)",
    )
