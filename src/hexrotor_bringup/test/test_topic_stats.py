"""topic_stats: counts, rates and gaps of a recorded stream."""
import numpy as np
import pytest
from hexrotor_bringup.analysis.topic_stats import topic_stats


def test_a_periodic_stream_with_one_stall() -> None:
    times = np.concatenate([np.arange(0, 100) * 5_000_000, 800_000_000 + np.arange(0, 100) * 5_000_000])
    stats = topic_stats(times)
    assert stats.count == 200
    assert stats.duration == pytest.approx(0.8 + 0.495)
    assert stats.median_period == pytest.approx(0.005)
    assert len(stats.gaps) == 1
    assert stats.gaps[0].start == pytest.approx(0.495)
    assert stats.gaps[0].length == pytest.approx(0.305)
    assert stats.rate == pytest.approx(199 / 1.295)


def test_jitter_is_not_a_gap_and_order_does_not_matter() -> None:
    rng = np.random.default_rng(1)
    times = (np.arange(1000) * 0.005 + rng.uniform(0, 0.004, 1000)) * 1e9
    stats = topic_stats(rng.permutation(times.astype(np.int64)))
    assert stats.gaps == ()
    assert stats.rate == pytest.approx(200, rel=0.01)


@pytest.mark.parametrize("times", [[], [7], [3, 3]])
def test_too_few_messages_have_no_rate(times) -> None:
    stats = topic_stats(times)
    assert stats.count == len(times)
    assert stats.rate == 0.0 and stats.gaps == () and stats.longest_gap == 0.0
