"""The virtual ISO 10819:2013 glove test in both domains, every band 25-1,250 Hz, every shipped glove.

The bare and gloved bent arm are stepped on the virtual shaker (the engine's RK4 at its "auto"
step) under a periodic multisine with a line every 2.5 Hz in each band; the TR from the last
period's FFT must equal the exact frequency-domain TR on the same lines within 2 % in every
band (issue 28). Run alone with::

    .venv/bin/python -m pytest -q -p no:cacheprovider tests/validation/test_glove_iso10819.py

(about 1 s per glove on an idle core; the stiff thin glove's 1.2 kHz layer mode halves the step).
"""

from __future__ import annotations

import numpy as np
import pytest

from hav_sim.frequency import glove as fglove
from hav_sim.model import glove as glove_model
from hav_sim.runner import glove as shaker


@pytest.mark.parametrize("name", glove_model.glove_names())
def test_time_domain_tr_within_two_percent_in_every_band(name):
    r = shaker.shaker_tr(name)
    assert r["bands_hz"] == list(map(float, fglove.BANDS_HZ))
    err = np.array(r["relative_error"])
    assert err.max() < 0.02, dict(zip(r["bands_hz"], err.round(4)))
    # and the lines' TR is the reported one's: the exact test at the same resolution
    np.testing.assert_allclose(r["tr_frequency"], fglove.glove_test(name, resolution_hz=2.5).tr, rtol=1e-12)
