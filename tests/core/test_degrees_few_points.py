# SPDX-License-Identifier: GPL-3.0-or-later
"""Longitude and latitude in a file of one or two points: refused where the digits decide it.

Three points or more are told by their spans (test_hostile_inputs.py); one or two have none to
compare. A GNSS or GIS export writes degrees to 6-10 decimals and heights to mm or cm; a metric
survey never writes micrometres for X and Y only.
"""

import pytest

from core import ResectionError
from core.formats.survey_files import read_control_points, read_image_points, read_odm_gcp


def _refused(read, text):
    with pytest.raises(ResectionError) as info:
        read(text)
    message = str(info.value)
    assert "nothing was imported" in message and "longitude and latitude in degrees" in message, message
    assert "projected coordinates in metres" in message, message
    return message


@pytest.mark.parametrize(
    "text",
    [
        "A 8.541721 47.376912 408.2\n",  # Zurich: longitude, latitude, height; one point
        "A 8.541721 47.376912 408.2\nB 8.541911 47.377051 409.9\n",  # two
        "name,X,Y,Z\nP,-122.419416,37.774929,16\n",  # San Francisco, a whole-metre height
        "A;-58.3815591;-34.6037232;25.35\n",  # Buenos Aires, 7 decimals
        "A 8.541721234 47.376912345 408.25\n",  # 9 decimals
        "A 47.376912 8.541721 408.2\n",  # latitude first
    ],
)
def test_one_or_two_points_in_degrees_are_refused(text):
    message = _refused(read_control_points, text)
    assert "are written to" in message, message


def test_the_message_quotes_the_point_as_written():
    message = _refused(read_control_points, "A 8.5417210 47.3769120 408.20\n")
    assert "X and Y (8.5417210, 47.3769120) are written to 7 decimals" in message, message
    assert "Z (408.20) to 2" in message, message


def test_image_points_and_a_gcp_file_of_one_or_two_points_in_degrees_are_refused():
    _refused(read_image_points, "A 8.541721 47.376912 408.2 100 200\n")
    gcp = "EPSG:32632\n8.541721 47.376912 408.2 100 200 a.jpg A\n8.541911 47.377051 409.9 300 210 a.jpg B\n"
    with pytest.raises(ResectionError, match="'EPSG:32632', but its X and Y .* longitude and latitude"):
        read_odm_gcp(gcp)


@pytest.mark.parametrize(
    "text",
    [
        "A 12.345 4.567 1.234\n",  # a local grid in metres, to the millimetre
        "A 12.345 4.567 1.234\nB 15.002 4.601 1.190\n",
        "A 47.3769 8.5417 408\n",  # 4 decimals: 0.1 mm, or 11 m in degrees: the digits do not decide
        "A 0.123456 0.654321 0.5\n",  # micrometres next to the origin (an object on a measuring table)
        "A 12.345600128173828 4.567800045013428 1.5\n",  # floats printed whole (a float32 export)
        "A 12.345678 4.567891 1.234567\n",  # Z written as finely as X and Y
        "A 12.345678 4.567891 0.000000\nB 12.412345 4.601234 3.000000\n",  # fixed 6 decimals: Z too
        "A 12.345678 4.567891 1.5\nB 52.345678 40.567891 2.5\n",  # 40 apart: not one site in degrees
        "A 512301.254321 5402011.512345 412.75\n",  # UTM: beyond any degree
        "A 0 0 0\nB 5.2 0 0\n",  # a room's corner and its next one
    ],
)
def test_metric_surveys_of_one_or_two_points_are_read(text):
    rows = read_control_points(text)
    assert [r.name for r in rows] == [line.split()[0] for line in text.splitlines()]
    assert rows[0].xyz == tuple(float(t) for t in text.split()[1:4])


def test_a_gcp_file_in_utm_of_two_points_is_read():
    gcp = (
        "EPSG:32632\n512301.254 5402011.512 408.2 100 200 a.jpg A\n"
        "512350.25 5402080.125 409.9 300 210 a.jpg B\n"
    )
    assert len(read_odm_gcp(gcp).points) == 2
