"""The soak test, one minute of it (issue 13; ``rlpr-lab bench --only soak`` runs ten):
``rlpr-lab serve --workers 2`` with tabs joining and leaving, 20 at once at the peak. Nothing
in the server log, every session freed, threads and open files back at the baseline, memory
within 10 % of its value after the warm-up, saved worlds and policies intact."""

from __future__ import annotations

import pytest

from bench.soak import measure_soak


@pytest.mark.slow(seconds=75)
def test_a_minute_of_tabs_joining_and_leaving_leaves_nothing_behind() -> None:
    figures = measure_soak(60.0, peak=20, workers=2)
    assert figures["log_errors"] == []
    assert figures["soak_errors"] == 0
    assert figures["soak_connect_failures"] == 0
    assert figures["soak_connects"] >= 60
    assert figures["soak_connects"] == figures["soak_disconnects"]
    assert figures["soak_peak_tabs"] == 20
    assert figures["soak_sessions_left"] == 0
    assert figures["soak_threads_delta"] <= 0 and figures["soak_fds_delta"] <= 0
    assert figures["soak_rss_growth"] <= 0.10
    assert figures["soak_saved"] >= 8 and figures["soak_saved_lost"] == 0
