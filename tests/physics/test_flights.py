"""Flights in closed form (:class:`~sandpic.physics.release.Flights`) against a lone body
thrown the same way in the solver (the pymunk engine), side walls included: where the two
are at the step the flight would land.

Stated tolerances, and why:

- Across (x): none in free flight (both move ``vx`` a step: 1e-9 px). After a bounce,
  ``(1 + e) |vx|``, one step's travel: the solver finds the contact only once the disc is
  inside the wall, the closed form reflects exactly at it (measured: 0.073 px at most).
- Down (y): none in free flight and after a bounce without friction (1e-9 px). The engines
  hold a body's velocity within ``c - G``, move it, then add gravity, and ``Flights`` does
  the same in closed form (adding ``G`` before the move put it ``G`` a step further down:
  0.56 px over a 70 px window's fall, at the defaults).
- Walls: a bounce off a wall with friction brakes the fall of both alike (the impact's
  normal impulse times the friction, taken from the downward speed).
"""

from __future__ import annotations

import numpy as np
import pytest

from sandpic import parse_scene
from sandpic.physics.engines import make_engine
from sandpic.physics.release import Flights
from sandpic.physics.stability import small_scene
from sandpic.physics.units import stepping

R = 0.5
Y0 = 10.0


def both(x0: float, vx: float, steps: int, *, width: int = 60, **physics: object):
    """The flight and the solver's body, launched at ``(x0, Y0)`` with ``(vx, 0)`` at step 0
    in a ``width`` x 400 px window; yields ``(n, closed form, solver)`` after each step ``n``,
    each as ``(x, y, vx, vy)``."""
    raw = small_scene(model="bcre", **physics)
    raw["window"] = {"width": width, "height": 400, "init_height": 16}
    scene = parse_scene(raw)
    s = stepping(scene)
    world = make_engine(scene, s, np.array([R]), np.array([np.pi * R**2]), engine="pymunk")
    world.add(np.array([0]), np.array([x0]), np.array([Y0]), np.array([vx]), np.zeros(1))
    p = scene.physics
    flights = Flights(
        s.gravity, s.terminal, width, p.restitution, np.array([R]), friction=p.friction
    )
    flights.launch(np.array([0]), np.array([x0]), np.array([Y0]), np.array([vx]), 0)
    for n in range(1, steps + 1):
        world.step()
        _, x, y, ux, uy = world.state()
        fx, fy, fvy, fvx = flights.at(n)
        yield n, (fx[0], fy[0], fvx[0], fvy[0]), (x[0], y[0], ux[0], uy[0])


LAND = 1000  # steps: a fall of about 150 px


@pytest.mark.parametrize("vx", [0.0, 0.004, -0.01])
def test_a_free_flight_lands_where_the_solver_lands(vx: float) -> None:
    """No wall on the way: the same position and velocities at every step."""
    for _, (fx, fy, fvx, fvy), (x, y, ux, uy) in both(30.0, vx, LAND):
        assert abs(x - fx) < 1e-9 and abs(ux - fvx) < 1e-12 and abs(uy - fvy) < 1e-12
        assert abs(y - fy) < 1e-9


@pytest.mark.parametrize(
    ("x0", "vx"), [(30.0, 0.159), (30.3, 0.08), (30.0, -0.159), (10.77, -0.03)]
)
def test_a_flight_off_a_wall_lands_where_the_solver_lands(x0: float, vx: float) -> None:
    """Thrown at the right wall (``vx > 0``) or the left one, with restitution 0.1 and no
    friction: at landing (150 px down) the closed form is within one step's travel of the
    solver across and at the same height, both moving away from the wall at ``-e vx``."""
    e = 0.1
    *_, (_, (fx, fy, fvx, fvy), (x, y, ux, uy)) = both(x0, vx, LAND, friction=0.0)
    assert abs(x - fx) <= (1.0 + e) * abs(vx)
    assert abs(y - fy) < 1e-9
    assert fvx == pytest.approx(-e * vx, abs=1e-12) and ux == pytest.approx(-e * vx, abs=1e-9)
    assert uy == pytest.approx(fvy, abs=1e-12)


@pytest.mark.parametrize("friction", [0.4, 1.5])
def test_a_flight_off_a_wall_with_friction_lands_where_the_solver_lands(friction: float) -> None:
    """The same as above at friction 0.4 (the default) and 1.5: the wall's friction brakes
    the fall of both alike. Down, within 0.1 px (the closed form ignoring the wall's
    friction was 1.90 px and 9.92 px further down by landing)."""
    *_, (_, (fx, fy, _, _), (x, y, _, _)) = both(30.0, 0.159, LAND, friction=friction)
    assert abs(x - fx) <= 1.1 * 0.159
    assert abs(y - fy) <= 0.1


def test_a_flight_stops_at_the_second_wall_where_the_solver_bounces_off_it_again() -> None:
    """In a 10 px window without friction a throw at 0.15 px a step reaches the right wall
    (step 30), comes back at ``e vx`` = 0.015 and reaches the left wall near step 630. The
    closed form stops it there for good (x = r); the solver bounces it off again at
    ``e**2 vx`` = 0.0015 a step, so the two part by that much a step: 2.6 px by step 2,400
    (measured; with restitution 0.9, up to 54 px by a 300 px fall in a 60 px window). Across they
    agree within one step's travel until the second wall, and after it within one step of
    the solver's second bounce; down, at the same height."""
    e, vx = 0.1, 0.15
    second = None
    for n, (fx, fy, fvx, _), (x, y, _, _) in both(5.0, vx, 2400, width=10, friction=0.0):
        assert abs(y - fy) < 1e-9
        if second is None and fx == R:
            second = n
            assert fvx == pytest.approx(-e * vx)  # handed over still pressing on the wall
        if second is None:
            assert abs(x - fx) <= (1.0 + e) * vx
        else:
            assert fx == R  # stopped
            assert abs((x - R) - e * e * vx * (n - second)) <= (1.0 + e) * vx
    assert second is not None and 600 < second < 660
    assert x - R > 2.5  # the solver's grain has left the wall: the closed form has not
