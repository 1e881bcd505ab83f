"""``ridecomfort bag info``: what a bag holds, as ``ros2 bag info`` shows it, and a missing bag as
one line with exit status 2."""

from clitest import assert_one_line_error, run, run_json

from ride_bag import BagWriter, qos
from ridecomfort_ros.messages import write_message


def write_imu_bag(path, n=5):
    from sensor_msgs.msg import Imu
    with BagWriter(path) as w:
        w.add_topic('/vehicle/seat/imu', 'sensor_msgs/msg/Imu', offered_qos=[qos.default_offer()])
        for i in range(n):
            m = Imu()
            m.header.stamp.sec, m.header.stamp.nanosec = 1, i * 5_000_000
            write_message(w, '/vehicle/seat/imu', m, 1_000_000_000 + i * 5_000_000)


def test_info(tmp_path):
    path = tmp_path / 'cli'
    write_imu_bag(path)
    out = run('bag', 'info', path, check=True).stdout
    assert '/vehicle/seat/imu  sensor_msgs/msg/Imu  count 5' in out
    info = run_json('bag', 'info', path)
    assert info['message_count'] == 5 and info['complete'] and info['topics'][0]['name'] == '/vehicle/seat/imu'
    assert_one_line_error(run('bag', 'info', tmp_path / 'nothing'), 'nothing')
