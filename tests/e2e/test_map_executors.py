"""rpm x torque maps on other executors: a process pool and a Dask cluster give the serial map's table and
landmarks, to the last digit (each torque is a task; the table is assembled in torque order, whatever order
they finished in)."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import pytest

import hbm_core as hc

ARGS = ((3000.0, 7000.0), (20.0, 60.0), 3)


@pytest.fixture(scope="module")
def serial():
    return hc.rpm_torque_map(hc.gear_pair_preset("light-load"), *ARGS)


def test_process_pool_gives_the_serial_map(serial, tmp_path):
    with ProcessPoolExecutor(2) as ex:
        m = hc.rpm_torque_map(hc.gear_pair_preset("light-load"), *ARGS, executor=ex, out=tmp_path)
    assert m.success and m.to_csv() == serial.to_csv() and m.landmarks_to_csv() == serial.landmarks_to_csv()
    assert sorted(p.name for p in (tmp_path / "torques").iterdir()) == ["T_20.0.json", "T_40.0.json", "T_60.0.json"]


def test_dask_local_cluster_gives_the_serial_map(serial):
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        m = hc.rpm_torque_map(hc.gear_pair_preset("light-load"), *ARGS, executor=client.get_executor())
    assert m.success and m.to_csv() == serial.to_csv() and m.landmarks_to_csv() == serial.landmarks_to_csv()
