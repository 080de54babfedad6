"""The integration scheme per system: chosen, checked, kept by clones and snapshots, same bits
for any thread count, and different from Verlet only where a contact begins or ends."""

import numpy as np
import pytest
from conftest import lattice

import granfault as gf
from granfault.errors import InvalidParameterError
from granfault.fault.scene import FaultParams


def _gas(scheme: str, threads: int = 1, **kw) -> gf.System:
    """A periodic frictional gas of 125 grains, dense enough for many collisions."""
    rng = np.random.default_rng(3)
    pos = lattice(5, spacing=1.05)
    return gf.System(pos, lx=5.25, ly=5.25, velocities=rng.normal(0, 0.5, pos.shape), dt=2e-3, scheme=scheme,
                     threads=threads, **kw)


def test_unknown_scheme_is_refused_with_the_choices():
    with pytest.raises(InvalidParameterError, match=r"scheme.*unknown integration scheme \"rk4\".*verlet.*onset"):
        _gas("rk4")
    sim = _gas("verlet")
    with pytest.raises(InvalidParameterError, match="scheme"):
        sim.scheme = "leapfrog"
    assert sim.scheme == "verlet"


def test_onset_needs_the_linear_law():
    with pytest.raises(InvalidParameterError, match="onset is defined for the linear law"):
        _gas("onset", grain_grain=gf.Contact(law="hertz"))
    with pytest.raises(InvalidParameterError, match="onset is defined for the linear law"):
        gf._core.collision(dt=1e-3, law="hertz", scheme="onset")
    with pytest.raises(InvalidParameterError, match="scheme"):
        FaultParams(law="hertz", scheme="onset").validate()
    with pytest.raises(InvalidParameterError, match="scheme"):
        FaultParams(scheme="rk4").validate()


@pytest.mark.parametrize("scheme", gf.SCHEMES)
def test_each_scheme_is_kept_and_exact_across_threads_clones_and_snapshots(scheme):
    a, b = _gas(scheme, 1), _gas(scheme, 2)
    assert a.scheme == scheme and a.config["scheme"] == scheme
    a.steps(300)
    c, d = a.clone(), gf.System.from_bytes(a.to_bytes())
    assert c.scheme == scheme and d.scheme == scheme
    b.steps(300)
    for s in (a, b, c, d):
        s.steps(400)
    ref = a.positions(unwrapped=True)
    for s in (b, c, d):
        assert np.array_equal(ref, s.positions(unwrapped=True)), scheme
        assert np.array_equal(a.velocities(), s.velocities()), scheme


def test_the_schemes_differ_and_a_switch_is_exact():
    a, b = _gas("verlet"), _gas("onset")
    a.steps(500)
    b.steps(500)
    assert not np.array_equal(a.velocities(), b.velocities())
    # a switch changes nothing but the steps after it: away and back continues bit for bit,
    # and a switched copy follows the other scheme
    c, d = b.clone(), b.clone()
    c.scheme = "verlet"
    c.scheme = "onset"
    d.scheme = "verlet"
    for s in (b, c, d):
        s.steps(300)
    assert np.array_equal(b.velocities(), c.velocities())
    assert not np.array_equal(b.velocities(), d.velocities())


def test_the_fault_takes_its_scheme_from_the_command_line():
    from granfault.cli.options import parse_overrides

    over = parse_overrides(["scheme=onset"], FaultParams)
    assert over == {"scheme": "onset"}
    FaultParams(**over).validate()
    assert FaultParams().scheme == "verlet"
