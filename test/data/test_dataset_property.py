"""Property: whatever bytes a demonstration file holds, reading it gives a Demonstration or a DatasetError."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bt_learner_ros.data.dataset import MAX_ABS_FEATURE, Demonstration, demonstration_csv, read_demonstration
from bt_learner_ros.errors import DatasetError

HEADER = b"t,action,d_a_b,dz_a_b\n"
# cells that look like the contract's, and some that break it
CELLS = st.sampled_from(["", "nan", "0", "0.1", "-1e-05", "1e6", "1e308", "inf", "-inf", "x", '"', "\x00",
                         "1_0", " 2 ", "\r", "Reach", "Ré", "é"])
ROWS = st.lists(st.lists(CELLS, min_size=0, max_size=5).map(lambda cells: ",".join(cells).encode()), max_size=8)
CSV_LIKE = ROWS.map(lambda rows: HEADER + b"\n".join(rows))
ANY_BYTES = st.one_of(st.binary(max_size=400), CSV_LIKE, CSV_LIKE.map(lambda b: b"\xef\xbb\xbf" + b),
                      st.tuples(CSV_LIKE, st.binary(max_size=8)).map(lambda parts: parts[0] + parts[1]))


def _read(data: bytes) -> Demonstration | DatasetError:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "p01" / "demo.csv"
        path.parent.mkdir()
        path.write_bytes(data)
        try:
            return read_demonstration(path)
        except DatasetError as err:
            assert str(path) in str(err) and "\n" not in str(err)  # one line, naming the file
            return err


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ANY_BYTES)
def test_any_bytes_give_a_demonstration_or_a_dataset_error(data: bytes) -> None:
    outcome = _read(data)  # any other exception fails the test
    if isinstance(outcome, Demonstration):
        assert outcome.n_samples >= 1 and outcome.values.shape == (outcome.n_samples, len(outcome.feature_names))
        assert np.all(np.diff(outcome.t) > 0) and np.all(np.isfinite(outcome.t))
        observed = outcome.values[~np.isnan(outcome.values)]
        assert np.all(np.abs(observed) <= MAX_ABS_FEATURE)
        assert any(outcome.actions)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.one_of(st.floats(-1e6, 1e6), st.just(math.nan)), st.sampled_from(["A", "B", ""])),
                min_size=1, max_size=20))
def test_written_demonstrations_read_back_the_same(rows: list[tuple[float, str]]) -> None:
    labels = [label for _, label in rows]
    labels[0] = "A"  # at least one labelled sample
    demo = Demonstration("p01", "demo", np.arange(len(rows)) * 0.1, labels, ["d_a_b"], [[v] for v, _ in rows])
    back = _read(demonstration_csv(demo).encode())
    assert isinstance(back, Demonstration)
    assert np.array_equal(back.values, demo.values, equal_nan=True) and back.actions.tolist() == labels
