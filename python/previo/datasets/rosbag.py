"""ROS 1 (.bag) and ROS 2 (folder with metadata.yaml) bags through `rosbags`: EuRoC topics by default,
/imu0 (sensor_msgs/Imu) and /cam0/image_raw (sensor_msgs/Image, mono8).

`load_rosbag` reads the IMU stream into memory and only the image index; images are decoded on
`frames.image(i)`. Stamps are the message header stamps (the bag's log time when a header stamp is zero).
`write_rosbag` writes a Dataset's IMU stream and, when it has images, its frames.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from previo.datasets.csvio import progress_bar
from previo.datasets.dataset import Dataset
from previo.datasets.errors import DatasetError
from previo.datasets.frames import Frames
from previo.datasets.imu import ImuData, check_imu

IMU_TOPIC = "/imu0"
IMAGE_TOPIC = "/cam0/image_raw"


def _typestore(ros1: bool):
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)


def _corrupt_bag_errors() -> tuple:
    """What rosbags and its deserializer raise on corrupted bytes (a bad chunk, a truncated message)."""
    import struct

    from rosbags.rosbag1 import ReaderError as Ros1Error
    from rosbags.rosbag2 import ReaderError as Ros2Error
    from rosbags.serde import SerdeError

    return (Ros1Error, Ros2Error, SerdeError, struct.error, ValueError, IndexError, KeyError, UnicodeDecodeError)


def _stamp_ns(msg, log_ns: int) -> int:
    st = msg.header.stamp
    ns = int(st.sec) * 1_000_000_000 + int(st.nanosec)
    return ns if ns > 0 else int(log_ns)


def load_rosbag(path, imu_topic: str = IMU_TOPIC, image_topic: str | None = IMAGE_TOPIC,
                progress: bool = False) -> Dataset:
    """Dataset (IMU, frames with lazy images) from a ROS 1 or ROS 2 bag. Errors name the bag and topic."""
    from rosbags.highlevel import AnyReader, AnyReaderError

    path = Path(os.fspath(path))
    if not path.exists():
        raise DatasetError(path, "bag not found")
    ros1 = path.is_file()
    try:
        reader = AnyReader([path], default_typestore=_typestore(ros1))
        reader.open()
    except (AnyReaderError, OSError) as e:
        raise DatasetError(path, f"cannot open as a ROS bag: {e}") from None
    try:
        topics = {c.topic for c in reader.connections}
        if imu_topic not in topics:
            raise DatasetError(path, f"no topic {imu_topic} (topics: {', '.join(sorted(topics))})", field="topic")
        imu_conns = [c for c in reader.connections if c.topic == imu_topic]
        n = sum(c.msgcount for c in imu_conns)
        t = np.empty(n, np.int64)
        v = np.empty((n, 6))
        for k, (conn, log_ns, raw) in enumerate(progress_bar(reader.messages(connections=imu_conns), total=n, desc="imu",
                                                             disable=not progress, leave=False)):
            m: Any = reader.deserialize(raw, conn.msgtype)
            t[k] = _stamp_ns(m, log_ns)
            w, a = m.angular_velocity, m.linear_acceleration
            v[k] = (w.x, w.y, w.z, a.x, a.y, a.z)
        bad = ~np.isfinite(v)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise DatasetError(path, f"{imu_topic} message {i}: value is not finite",
                               field=["w_x", "w_y", "w_z", "a_x", "a_y", "a_z"][j])
        imu = check_imu(ImuData(t, v[:, :3], v[:, 3:]), f"{path} [{imu_topic}]", np.arange(1, n + 1))
        frames = None
        if image_topic is not None and image_topic in topics:
            img_conns = [c for c in reader.connections if c.topic == image_topic]
            stamp_list: list[int] = []
            logs: list[int] = []
            for conn, log_ns, raw in reader.messages(connections=img_conns):
                stamp_list.append(_stamp_ns(reader.deserialize(raw, conn.msgtype), log_ns))
                logs.append(log_ns)
            stamps = np.array(stamp_list, np.int64)
            if np.any(np.diff(stamps) <= 0):
                i = int(np.argmax(np.diff(stamps) <= 0)) + 1
                raise DatasetError(path, f"{image_topic} message {i}: stamp {stamps[i]} not after {stamps[i - 1]}",
                                   field="header.stamp")
            frames = Frames(stamps, loader=_ImageLoader(path, ros1, image_topic, logs))
    except DatasetError:
        raise
    except _corrupt_bag_errors() as e:
        raise DatasetError(path, f"corrupted bag: {type(e).__name__}: {e}") from None
    finally:
        reader.close()
    return Dataset(path.stem, imu, None, frames, path=os.fspath(path))


class _ImageLoader:
    """Decodes frame i by reading the one image message at its log time."""

    def __init__(self, path: Path, ros1: bool, topic: str, log_ns: list[int]):
        self.path, self.ros1, self.topic, self.log_ns = path, ros1, topic, log_ns

    def __call__(self, i: int) -> np.ndarray:
        from rosbags.highlevel import AnyReader

        try:
            with AnyReader([self.path], default_typestore=_typestore(self.ros1)) as reader:
                conns = [c for c in reader.connections if c.topic == self.topic]
                t = self.log_ns[i]
                for conn, _, raw in reader.messages(connections=conns, start=t, stop=t + 1):
                    return _decode(reader.deserialize(raw, conn.msgtype), self.path)
        except DatasetError:
            raise
        except _corrupt_bag_errors() as e:
            raise DatasetError(self.path, f"{self.topic}: image of frame {i}: corrupted bag: {type(e).__name__}: {e}") from None
        raise DatasetError(self.path, f"{self.topic}: image of frame {i} not found")


_DTYPES = {"mono8": (np.uint8, 1), "mono16": (np.uint16, 1), "8UC1": (np.uint8, 1), "bgr8": (np.uint8, 3),
           "rgb8": (np.uint8, 3)}


def _decode(m, path) -> np.ndarray:
    if m.encoding not in _DTYPES:
        raise DatasetError(path, f"image encoding '{m.encoding}' not supported ({', '.join(_DTYPES)})", field="encoding")
    dtype, ch = _DTYPES[m.encoding]
    data = np.frombuffer(bytes(m.data), dtype=dtype)
    size = np.dtype(dtype).itemsize
    if m.is_bigendian and size > 1:
        data = data.byteswap()
    rows = data.reshape(m.height, m.step // size)
    img = rows[:, : m.width * ch]
    return img.reshape(m.height, m.width, ch) if ch > 1 else img.copy()


def write_rosbag(dataset: Dataset, path, ros1: bool = True, imu_topic: str = IMU_TOPIC,
                 image_topic: str = IMAGE_TOPIC, progress: bool = False) -> str:
    """Writes the IMU stream (sensor_msgs/Imu, orientation unknown: covariance[0] = -1) and, if the frames
    have images, sensor_msgs/Image (mono8 for 2-D uint8 arrays). ros1: a .bag file, else a ROS 2 folder."""
    path = os.fspath(path)
    ts = _typestore(ros1)
    T = ts.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    Imu, Vec3, Quat = T["sensor_msgs/msg/Imu"], T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    Image = T["sensor_msgs/msg/Image"]
    ser = ts.serialize_ros1 if ros1 else ts.serialize_cdr

    def header(t_ns: int, seq: int, frame: str):
        stamp = Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))
        return Header(seq=seq, stamp=stamp, frame_id=frame) if ros1 else Header(stamp=stamp, frame_id=frame)

    writer: Any
    if ros1:
        from rosbags.rosbag1 import Writer as Writer1

        writer = Writer1(path)
    else:
        from rosbags.rosbag2 import Writer as Writer2

        writer = Writer2(path, version=9)
    orient_cov = np.zeros(9)
    orient_cov[0] = -1.0  # REP 145: orientation not provided
    zero9 = np.zeros(9)
    with writer:
        conn = writer.add_connection(imu_topic, Imu.__msgtype__, typestore=ts)
        imu = dataset.imu
        for k in progress_bar(range(len(imu)), desc="imu -> bag", disable=not progress, leave=False):
            t = int(imu.t_ns[k])
            g, a = imu.gyro[k], imu.acc[k]
            msg = Imu(header=header(t, k, "imu0"), orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0),
                      orientation_covariance=orient_cov, angular_velocity=Vec3(x=g[0], y=g[1], z=g[2]),
                      angular_velocity_covariance=zero9, linear_acceleration=Vec3(x=a[0], y=a[1], z=a[2]),
                      linear_acceleration_covariance=zero9)
            writer.write(conn, t, ser(msg, Imu.__msgtype__))
        fr = dataset.frames
        if fr is not None and fr.has_images:
            conn = writer.add_connection(image_topic, Image.__msgtype__, typestore=ts)
            for i in progress_bar(range(len(fr)), desc="images -> bag", disable=not progress, leave=False):
                img = np.ascontiguousarray(fr.image(i))
                if img.dtype != np.uint8 or img.ndim != 2:
                    raise ValueError(f"frame {i}: only 2-D uint8 (mono8) images can be written, got "
                                     f"{img.dtype} {img.shape}")
                t = int(fr.t_ns[i])
                msg = Image(header=header(t, i, "cam0"), height=img.shape[0], width=img.shape[1], encoding="mono8",
                            is_bigendian=0, step=img.shape[1], data=img.reshape(-1))
                writer.write(conn, t, ser(msg, Image.__msgtype__))
    return path
