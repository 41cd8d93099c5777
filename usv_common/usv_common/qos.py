"""QoS profiles of the graph's topics (SPEC §8), and QoS <-> the rosbag2 bag's QoS dictionaries."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from usv_core.recording.metadata import qos_dict

#: Latched topics: /map, /usv/fault, /usv/reference_path (reliable, transient-local, depth 1).
LATCHED = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

#: Streams where no message may be lost in lock-step (odometry, commands, status).
#: The depth is the writer's history, i.e. how long a reader may stall and still have every sample
#: repaired: a lock-step run at 20x real time publishes 200 samples/s per topic, so 1000 covers a
#: 5 s stall of the recorder (with depth 50 a 1 s stall lost ~9 % of the messages;
#: test/recording/test_recorder_stall.py). Costs ~1 MB per publisher.
RELIABLE = QoSProfile(
    depth=1000,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: /clock (reliable like the streams, and with their history, so a recording keeps every tick).
CLOCK = QoSProfile(
    depth=1000,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def bag_qos(q: QoSProfile) -> dict:
    """rclpy QoSProfile -> the rosbag2 v9 dictionary (a publisher's offered profile in the bag)."""
    return qos_dict(q.history.name.lower(), q.depth, q.reliability.name.lower(), q.durability.name.lower(),
                    q.liveliness.name.lower(), q.deadline.nanoseconds, q.lifespan.nanoseconds,
                    q.liveliness_lease_duration.nanoseconds, q.avoid_ros_namespace_conventions)


def recorded_qos(profiles: list[dict]) -> QoSProfile:
    """A publisher QoS reproducing the first recorded profile (reliable, volatile, 10 if none)."""
    q = profiles[0] if profiles else {}
    reliability = ReliabilityPolicy.BEST_EFFORT if q.get("reliability") == "best_effort" else ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy.TRANSIENT_LOCAL if q.get("durability") == "transient_local" \
        else DurabilityPolicy.VOLATILE
    depth = int(q.get("depth") or 10)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(1, min(depth, 10000)),
                      reliability=reliability, durability=durability)
