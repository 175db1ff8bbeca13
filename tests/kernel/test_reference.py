"""Self-checks of the independent references (so a wrong reference cannot pass silently)."""

import numpy as np

from reference import foh_response, mck, newmark_held_response, zoh_response


def test_foh_reference_is_the_limit_of_fine_zero_order_holds():
    rng = np.random.default_rng(3)
    a = rng.normal(size=200)
    M, K, C = mck()
    _, _, foh = foh_response(M, K, C, a, 0.02)
    k = 64
    fine = np.interp(np.arange(199 * k) / k, np.arange(200), a)  # the record, interpolated
    fine_mid = fine + 0.5 * np.diff(np.append(fine, a[-1]))       # midpoint hold: 2nd order
    _, _, zoh = zoh_response(M, K, C, fine_mid, 0.02 / k)
    assert np.max(np.abs(zoh[::k] - foh)) < 1e-4 * np.max(np.abs(foh))


def test_newmark_reference_converges_to_the_exact_hold():
    M, K, C = mck()
    a = np.sin(np.arange(100) * 0.1)
    _, _, exact = zoh_response(M, K, C, a, 0.02)
    errs = [np.max(np.abs(newmark_held_response(M, K, C, a, 0.02, substeps=s)[2] - exact))
            for s in (4, 8)]
    assert errs[1] < errs[0] / 3.5 and errs[1] < 1e-3 * np.max(np.abs(exact))
