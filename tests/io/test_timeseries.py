import numpy as np
import pytest

from agglodem.errors import InputError
from agglodem.io.timeseries import TimeSeriesWriter, read_timeseries

COLUMNS = {"time_s": "s", "kinetic_energy_j": "J", "n_fragments": "1"}


def test_rows_roundtrip_with_units_order_and_dtypes(tmp_path):
    path = tmp_path / "series.h5"
    with TimeSeriesWriter(path, COLUMNS, attrs={"interval_s": 1e-7}) as ts:
        for k in range(100):
            ts.append(time_s=k * 1e-7, kinetic_energy_j=np.float64(1e-12 / (k + 1)),
                      n_fragments=k // 10)
        assert len(ts) == 100
    got = read_timeseries(path)
    assert list(got.columns) == list(COLUMNS) and got.units == COLUMNS
    assert got.attrs == {"interval_s": 1e-7}
    assert np.array_equal(got.columns["time_s"], np.arange(100) * 1e-7)
    assert got.columns["kinetic_energy_j"][3] == 1e-12 / 4
    assert got.columns["n_fragments"].dtype == np.int64 and got.columns["n_fragments"][-1] == 9


def test_each_flush_leaves_a_complete_file_and_the_rows_so_far(tmp_path):
    path = tmp_path / "series.h5"
    ts = TimeSeriesWriter(path, {"time_s": "s"}, flush_every=2)
    ts.append(time_s=0.0)
    assert not path.exists()
    ts.append(time_s=1.0)
    assert list(read_timeseries(path).columns["time_s"]) == [0.0, 1.0]
    ts.append(time_s=2.0)
    ts.close()
    assert list(read_timeseries(path).columns["time_s"]) == [0.0, 1.0, 2.0]
    assert [p.name for p in tmp_path.iterdir()] == ["series.h5"]
    with pytest.raises(InputError, match="closed"):
        ts.append(time_s=3.0)


def test_rows_before_an_exception_are_kept(tmp_path):
    path = tmp_path / "series.h5"
    with pytest.raises(FloatingPointError):
        with TimeSeriesWriter(path, {"time_s": "s"}) as ts:
            ts.append(time_s=0.5)
            raise FloatingPointError("unstable")
    assert list(read_timeseries(path).columns["time_s"]) == [0.5]


def test_empty_series_writes_empty_columns(tmp_path):
    path = tmp_path / "series.h5"
    TimeSeriesWriter(path, COLUMNS).close()
    got = read_timeseries(path)
    assert all(col.shape == (0,) for col in got.columns.values())


@pytest.mark.parametrize("row, message", [
    ({"time_s": 0.0}, "missing columns"),
    ({"time_s": 0.0, "kinetic_energy_j": 1.0, "n_fragments": 1, "extra": 1}, "unknown columns"),
    ({"time_s": [0.0], "kinetic_energy_j": 1.0, "n_fragments": 1}, "real scalar"),
    ({"time_s": "0", "kinetic_energy_j": 1.0, "n_fragments": 1}, "real scalar"),
])
def test_bad_rows_are_refused(tmp_path, row, message):
    ts = TimeSeriesWriter(tmp_path / "series.h5", COLUMNS)
    with pytest.raises(InputError, match=message):
        ts.append(**row)
    assert len(ts) == 0


def test_writer_checks_the_directory_and_columns_up_front(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        TimeSeriesWriter(tmp_path / "missing" / "series.h5", COLUMNS)
    with pytest.raises(InputError, match="unit of column 'time_s'"):
        TimeSeriesWriter(tmp_path / "series.h5", {"time_s": None})
