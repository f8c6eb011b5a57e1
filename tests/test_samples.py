"""The compiled per-sample observables (energy, clip count) against the numpy formulas."""

from __future__ import annotations

import numpy as np
import pytest

from nanorotor.feedback import Feedback, modulation
from nanorotor.integrators.samples import energy_and_clips
from nanorotor.models.vector import axis_rate
from nanorotor.state import energy_vector
from nanorotor.system import System
from nanorotor.thermal import thermal_states
from nanorotor.trap import Trap


@pytest.mark.parametrize("signal", ["py", "pz", "py+pz", "xi", "eta", "xi+eta"])
@pytest.mark.parametrize("theta", [0.0, 0.3])
def test_energy_and_clips_match_numpy(signal, theta):
    fb = Feedback(signal, 3e10)  # strong enough that some samples have 1 + chi R^2 q q' < 0
    s = System(trap=Trap(angular_frequency=2.19e6, ellipticity=theta), feedback=fb)
    n, L = thermal_states(s, range(60), 4).to_vector(s)
    n, L = n.reshape(6, 10, 3), L.reshape(6, 10, 3)  # 6 "trajectories" x 10 "samples"
    times = np.linspace(0.0, 1e-3, 10)
    chi_r2 = fb.strength_at(times) * s.feedback_length**2
    e, clips = energy_and_clips(
        n,
        L,
        inertia_perp=s.inertia_perp,
        depth=s.depth,
        ellipticity=theta,
        signal=signal,
        chi_r2=chi_r2,
    )
    np.testing.assert_allclose(
        e, energy_vector(n, L, s.inertia_perp, s.depth, theta), rtol=1e-13, atol=0
    )
    qq = fb.product(n, axis_rate(n, L, s.inertia_perp))
    want = np.sum(modulation(qq, fb.strength_at(times)[None, :], s.feedback_length) < 0, axis=1)
    np.testing.assert_array_equal(clips, want)
    assert want.sum() > 0


def test_no_feedback_counts_nothing():
    s = System(trap=Trap(angular_frequency=2.19e6))
    n, L = thermal_states(s, range(5), 1).to_vector(s)
    e, clips = energy_and_clips(
        n[:, None], L[:, None], inertia_perp=s.inertia_perp, depth=s.depth, ellipticity=0.0
    )
    assert e.shape == (5, 1) and np.all(clips == 0)


def test_small_page_arrays_are_plain_writable_float_arrays():
    """empty_small_pages: the kept energies' buffer is an ordinary float64 array (writable, its
    own memory, picklable), small ones plain numpy.empty."""
    import pickle

    from nanorotor.integrators.samples import empty_small_pages

    big = empty_small_pages((64, 8193))  # 4.2 MB: a mapping of its own
    small = empty_small_pages((3, 4))
    for a, shape in ((big, (64, 8193)), (small, (3, 4))):
        assert a.shape == shape and a.dtype == np.float64 and a.flags.writeable
        a[...] = 1.5
        assert a.flags.c_contiguous and float(a.sum()) == 1.5 * a.size
    other = empty_small_pages((64, 8193))
    other[...] = 0.0
    assert not np.shares_memory(big, other) and float(big.sum()) == 1.5 * big.size
    back = pickle.loads(pickle.dumps(big))
    assert np.array_equal(back, big)
