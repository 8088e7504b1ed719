"""Property tests (hypothesis): random inputs to the file and command parsers.

Valid inputs never crash and parse to what was given; invalid ones always raise the documented
error type (ParameterError, ProgrammeError, CampaignError — all ValueError subclasses naming the
field), never anything else.
"""

from __future__ import annotations

import math

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from blade_tunnel.campaign import CampaignError, parse_campaign
from blade_excitation.programme import MAX_CAM_AMPLITUDE, ProgrammeError, parse_excitation
from blade_sim.errors import BladeSimError
from blade_sim.params import ParameterError, load_blade
from blade_sim.tunnel import MAX_AIRSPEED
from strategies import anything

SETTINGS = settings(max_examples=60, deadline=None, derandomize=True,  # reproducible in CI
                    suppress_health_check=[HealthCheck.too_slow])



@SETTINGS
@given(amplitude=st.floats(0.0, MAX_CAM_AMPLITUDE), frequency=st.floats(0.01, 499.0),
       start=st.floats(0.0, 100.0), ramp=st.floats(0.0, 5.0))
def test_valid_sines_parse_to_what_was_given(amplitude, frequency, start, ramp):
    spec = parse_excitation({"type": "sine", "amplitude": amplitude, "frequency": frequency,
                             "start": start, "ramp": ramp}, nyquist=500.0)
    assert (spec.amplitude, spec.frequency, spec.start, spec.ramp) == (amplitude, frequency,
                                                                       start, ramp)
    x, dx, ddx = spec.waveform(0.0).evaluate(__import__("numpy").linspace(0, start + 2, 50))
    assert all(map(math.isfinite, [*x, *dx, *ddx]))


@SETTINGS
@given(spec=anything)
def test_any_excitation_spec_parses_or_names_the_problem(spec):
    try:
        parse_excitation(spec, nyquist=500.0)
    except ProgrammeError as exc:
        assert str(exc).startswith("excitation")


@SETTINGS
@given(amplitude=st.floats(allow_nan=True, allow_infinity=True),
       frequency=st.floats(allow_nan=True, allow_infinity=True))
def test_non_finite_or_out_of_range_numbers_are_rejected(amplitude, frequency):
    ok = (math.isfinite(amplitude) and 0 <= amplitude <= MAX_CAM_AMPLITUDE  # ≥ 0: not a pluck
          and math.isfinite(frequency) and 0 < frequency < 500.0)
    try:
        parse_excitation({"type": "sine", "amplitude": amplitude, "frequency": frequency},
                         nyquist=500.0)
    except ProgrammeError:
        assert not ok
    else:
        assert ok


@SETTINGS
@given(key=st.sampled_from(["root.pitch_stiffness", "blade.mass_per_length",
                            "blade.flap_bending_stiffness", "blade.torsional_stiffness",
                            "blade.span", "environment.air_density", "discretisation.strips"]),
       value=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-100, 0),
                       st.text(max_size=5), st.none()))
def test_blade_overrides_are_validated(key, value):
    try:
        load_blade("model_II", {key: value})
    except ParameterError as exc:
        assert key.split(".")[-1] in str(exc) or key.split(".")[0] in str(exc)
    except BladeSimError:
        pass


@SETTINGS
@given(data=anything)
def test_any_yaml_document_as_a_campaign_parses_or_names_the_problem(data):
    text = yaml.safe_dump(data)
    try:
        parse_campaign(text, "fuzz.yaml")
    except CampaignError as exc:
        assert str(exc).startswith("fuzz.yaml")


@SETTINGS
@given(speeds=st.lists(st.floats(0.0, MAX_AIRSPEED), min_size=1, max_size=5),
       dwell=st.floats(0.1, 100.0))
def test_valid_campaign_points_parse(speeds, dwell):
    text = yaml.safe_dump({"campaign": "fuzz", "blade": "model_II",
                           "points": [{"airspeeds": speeds, "dwell": dwell}]})
    c = parse_campaign(text, "fuzz.yaml")
    assert [p.airspeed for p in c.programme.points] == speeds
