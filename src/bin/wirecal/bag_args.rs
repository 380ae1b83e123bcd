//! `wirecal import BAG.mcap`: the ROS 2 topic mapping's flags (docs/ros2.md).

use wirecal::log::ros2::{Clock, Topics, WireUnit};

/// Where a ROS 2 bag holds the joints, the wires and the tracker.
#[derive(clap::Args, Clone)]
#[command(next_help_heading = "ROS 2 bags (docs/ros2.md)")]
pub(crate) struct BagArgs {
    /// The joints' topic (sensor_msgs/msg/JointState).
    #[arg(long, value_name = "TOPIC", default_value = "/joint_states")]
    joints: String,
    /// The robot's joints by their names in the bag, base to wrist, comma-separated (default: the robot's own joint names).
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    joint_names: Option<Vec<String>>,
    /// The wire sensors' topic (sensor_msgs/msg/JointState, one name per sensor, or std_msgs/msg/Float64MultiArray in the rig's order).
    #[arg(long, value_name = "TOPIC", default_value = "/wire_sensors")]
    wires: String,
    /// The sensors' names in a JointState wire topic, the rig's order, comma-separated (default: the rig's, S1 …).
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    wire_names: Option<Vec<String>>,
    /// What the wire values are: m (extension since zeroing at home) or counts (times --resolution).
    #[arg(long, value_enum, default_value = "m")]
    wire_unit: WireUnit,
    /// A tracker rig's topic (geometry_msgs/msg/PointStamped or PoseStamped, frame id = reflector name).
    #[arg(long, value_name = "TOPIC", default_value = "/tracker")]
    tracker: String,
    /// Which time a sample gets: header (the stamps, falling back to the log time) or log.
    #[arg(long, value_enum, default_value = "header")]
    time: Clock,
}

impl BagArgs {
    pub(crate) fn topics(&self) -> Topics {
        Topics {
            joints: self.joints.clone(),
            joint_names: self.joint_names.clone(),
            wires: self.wires.clone(),
            wire_names: self.wire_names.clone(),
            wire_unit: self.wire_unit,
            tracker: self.tracker.clone(),
            time: self.time,
        }
    }
}
