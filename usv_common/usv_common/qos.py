"""QoS profiles of the graph's topics (SPEC §8)."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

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
