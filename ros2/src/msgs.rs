//! The messages and service payloads of the crate as Rust types with their
//! CDR form. Field names and order follow `ros2/interfaces/` (checked in the
//! tests against the parsed definitions and rosbags' bytes).

use crate::cdr::{Message, Reader, Writer};
use crate::error::CdrError;

macro_rules! msg {
    ($ty:ident, $name:expr, |$s:ident, $w:ident| $write:block, |$r:ident| $read:expr) => {
        impl Message for $ty {
            const TYPE_NAME: &'static str = $name;
            fn write(&self, $w: &mut Writer) {
                let $s = self;
                $write
            }
            fn read($r: &mut Reader<'_>) -> Result<Self, CdrError> {
                Ok($read)
            }
        }
    };
}

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, 0 ..< 1e9.
    pub nanosec: u32,
}
msg!(
    Time,
    "builtin_interfaces/msg/Time",
    |s, w| {
        w.i32(s.sec);
        w.u32(s.nanosec);
    },
    |r| Time { sec: r.i32("Time.sec")?, nanosec: r.u32("Time.nanosec")? }
);

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Header {
    /// Stamp.
    pub stamp: Time,
    /// Frame.
    pub frame_id: String,
}
msg!(
    Header,
    "std_msgs/msg/Header",
    |s, w| {
        s.stamp.write(w);
        w.string(&s.frame_id);
    },
    |r| Header { stamp: Time::read(r)?, frame_id: r.string("Header.frame_id")? }
);

/// `std_msgs/msg/String`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}
msg!(
    StringMsg,
    "std_msgs/msg/String",
    |s, w| {
        w.string(&s.data);
    },
    |r| StringMsg { data: r.string("String.data")? }
);

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct MultiArrayDimension {
    /// Label.
    pub label: String,
    /// Size.
    pub size: u32,
    /// Stride.
    pub stride: u32,
}
msg!(
    MultiArrayDimension,
    "std_msgs/msg/MultiArrayDimension",
    |s, w| {
        w.string(&s.label);
        w.u32(s.size);
        w.u32(s.stride);
    },
    |r| MultiArrayDimension {
        label: r.string("MultiArrayDimension.label")?,
        size: r.u32("MultiArrayDimension.size")?,
        stride: r.u32("MultiArrayDimension.stride")?,
    }
);

/// `std_msgs/msg/MultiArrayLayout`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct MultiArrayLayout {
    /// Dimensions.
    pub dim: Vec<MultiArrayDimension>,
    /// Offset.
    pub data_offset: u32,
}
msg!(
    MultiArrayLayout,
    "std_msgs/msg/MultiArrayLayout",
    |s, w| {
        w.len(s.dim.len());
        for d in &s.dim {
            d.write(w);
        }
        w.u32(s.data_offset);
    },
    |r| {
        let n = r.count("MultiArrayLayout.dim", 13)?;
        let dim = (0..n).map(|_| MultiArrayDimension::read(r)).collect::<Result<_, _>>()?;
        MultiArrayLayout { dim, data_offset: r.u32("MultiArrayLayout.data_offset")? }
    }
);

/// `std_msgs/msg/Float64MultiArray`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Float64MultiArray {
    /// Layout.
    pub layout: MultiArrayLayout,
    /// Data.
    pub data: Vec<f64>,
}
msg!(
    Float64MultiArray,
    "std_msgs/msg/Float64MultiArray",
    |s, w| {
        s.layout.write(w);
        w.f64_seq(&s.data);
    },
    |r| Float64MultiArray { layout: MultiArrayLayout::read(r)?, data: r.f64_seq("Float64MultiArray.data")? }
);

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}
msg!(
    Vector3,
    "geometry_msgs/msg/Vector3",
    |s, w| {
        w.f64(s.x);
        w.f64(s.y);
        w.f64(s.z);
    },
    |r| Vector3 { x: r.f64("Vector3.x")?, y: r.f64("Vector3.y")?, z: r.f64("Vector3.z")? }
);

/// `geometry_msgs/msg/Point`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Point {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}
msg!(
    Point,
    "geometry_msgs/msg/Point",
    |s, w| {
        w.f64(s.x);
        w.f64(s.y);
        w.f64(s.z);
    },
    |r| Point { x: r.f64("Point.x")?, y: r.f64("Point.y")?, z: r.f64("Point.z")? }
);

/// `geometry_msgs/msg/Quaternion` (x, y, z, w order, as in ROS).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}
impl Default for Quaternion {
    fn default() -> Self {
        Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }
    }
}
msg!(
    Quaternion,
    "geometry_msgs/msg/Quaternion",
    |s, w| {
        w.f64(s.x);
        w.f64(s.y);
        w.f64(s.z);
        w.f64(s.w);
    },
    |r| Quaternion {
        x: r.f64("Quaternion.x")?,
        y: r.f64("Quaternion.y")?,
        z: r.f64("Quaternion.z")?,
        w: r.f64("Quaternion.w")?,
    }
);

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}
msg!(
    Pose,
    "geometry_msgs/msg/Pose",
    |s, w| {
        s.position.write(w);
        s.orientation.write(w);
    },
    |r| Pose { position: Point::read(r)?, orientation: Quaternion::read(r)? }
);

/// `geometry_msgs/msg/Twist`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// Linear velocity.
    pub linear: Vector3,
    /// Angular velocity.
    pub angular: Vector3,
}
msg!(
    Twist,
    "geometry_msgs/msg/Twist",
    |s, w| {
        s.linear.write(w);
        s.angular.write(w);
    },
    |r| Twist { linear: Vector3::read(r)?, angular: Vector3::read(r)? }
);

/// `geometry_msgs/msg/Transform`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Transform {
    /// Translation.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}
msg!(
    Transform,
    "geometry_msgs/msg/Transform",
    |s, w| {
        s.translation.write(w);
        s.rotation.write(w);
    },
    |r| Transform { translation: Vector3::read(r)?, rotation: Quaternion::read(r)? }
);

/// `geometry_msgs/msg/TransformStamped`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TransformStamped {
    /// Header (parent frame).
    pub header: Header,
    /// Child frame.
    pub child_frame_id: String,
    /// Transform.
    pub transform: Transform,
}
msg!(
    TransformStamped,
    "geometry_msgs/msg/TransformStamped",
    |s, w| {
        s.header.write(w);
        w.string(&s.child_frame_id);
        s.transform.write(w);
    },
    |r| TransformStamped {
        header: Header::read(r)?,
        child_frame_id: r.string("TransformStamped.child_frame_id")?,
        transform: Transform::read(r)?,
    }
);

/// A message of a value and its row-major 6×6 covariance.
macro_rules! with_covariance {
    ($name:ident, $type:literal, $field:ident: $inner:ident) => {
        #[doc = concat!("`", $type, "`.")]
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct $name {
            #[doc = concat!("The ", stringify!($inner), ".")]
            pub $field: $inner,
            /// Row-major 6×6 covariance.
            pub covariance: [f64; 36],
        }
        impl Default for $name {
            fn default() -> Self {
                $name { $field: $inner::default(), covariance: [0.0; 36] }
            }
        }
        msg!(
            $name,
            $type,
            |s, w| {
                s.$field.write(w);
                w.f64_array(&s.covariance);
            },
            |r| $name { $field: $inner::read(r)?, covariance: r.f64_array(concat!(stringify!($name), ".covariance"))? }
        );
    };
}
with_covariance!(PoseWithCovariance, "geometry_msgs/msg/PoseWithCovariance", pose: Pose);
with_covariance!(TwistWithCovariance, "geometry_msgs/msg/TwistWithCovariance", twist: Twist);

/// `tf2_msgs/msg/TFMessage`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TfMessage {
    /// Transforms.
    pub transforms: Vec<TransformStamped>,
}
msg!(
    TfMessage,
    "tf2_msgs/msg/TFMessage",
    |s, w| {
        w.len(s.transforms.len());
        for t in &s.transforms {
            t.write(w);
        }
    },
    |r| {
        let n = r.count("TFMessage.transforms", 74)?;
        TfMessage { transforms: (0..n).map(|_| TransformStamped::read(r)).collect::<Result<_, _>>()? }
    }
);

/// `nav_msgs/msg/Odometry`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Odometry {
    /// Header (the pose's frame).
    pub header: Header,
    /// The twist's frame.
    pub child_frame_id: String,
    /// Pose in `header.frame_id`.
    pub pose: PoseWithCovariance,
    /// Twist in `child_frame_id`.
    pub twist: TwistWithCovariance,
}
msg!(
    Odometry,
    "nav_msgs/msg/Odometry",
    |s, w| {
        s.header.write(w);
        w.string(&s.child_frame_id);
        s.pose.write(w);
        s.twist.write(w);
    },
    |r| Odometry {
        header: Header::read(r)?,
        child_frame_id: r.string("Odometry.child_frame_id")?,
        pose: PoseWithCovariance::read(r)?,
        twist: TwistWithCovariance::read(r)?,
    }
);

/// `sensor_msgs/msg/JointState`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointState {
    /// Header.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions, rad.
    pub position: Vec<f64>,
    /// Velocities, rad/s.
    pub velocity: Vec<f64>,
    /// Efforts, N·m.
    pub effort: Vec<f64>,
}
msg!(
    JointState,
    "sensor_msgs/msg/JointState",
    |s, w| {
        s.header.write(w);
        w.string_seq(&s.name);
        w.f64_seq(&s.position);
        w.f64_seq(&s.velocity);
        w.f64_seq(&s.effort);
    },
    |r| JointState {
        header: Header::read(r)?,
        name: r.string_seq("JointState.name")?,
        position: r.f64_seq("JointState.position")?,
        velocity: r.f64_seq("JointState.velocity")?,
        effort: r.f64_seq("JointState.effort")?,
    }
);

/// `sensor_msgs/msg/Imu`.
#[derive(Debug, Clone, PartialEq)]
pub struct Imu {
    /// Header.
    pub header: Header,
    /// Orientation.
    pub orientation: Quaternion,
    /// Covariance (element 0 = −1: no estimate).
    pub orientation_covariance: [f64; 9],
    /// Angular velocity.
    pub angular_velocity: Vector3,
    /// Covariance.
    pub angular_velocity_covariance: [f64; 9],
    /// Linear acceleration (specific force).
    pub linear_acceleration: Vector3,
    /// Covariance (element 0 = −1: no estimate).
    pub linear_acceleration_covariance: [f64; 9],
}
impl Default for Imu {
    fn default() -> Self {
        Imu {
            header: Header::default(),
            orientation: Quaternion::default(),
            orientation_covariance: [0.0; 9],
            angular_velocity: Vector3::default(),
            angular_velocity_covariance: [0.0; 9],
            linear_acceleration: Vector3::default(),
            linear_acceleration_covariance: [0.0; 9],
        }
    }
}
msg!(
    Imu,
    "sensor_msgs/msg/Imu",
    |s, w| {
        s.header.write(w);
        s.orientation.write(w);
        w.f64_array(&s.orientation_covariance);
        s.angular_velocity.write(w);
        w.f64_array(&s.angular_velocity_covariance);
        s.linear_acceleration.write(w);
        w.f64_array(&s.linear_acceleration_covariance);
    },
    |r| Imu {
        header: Header::read(r)?,
        orientation: Quaternion::read(r)?,
        orientation_covariance: r.f64_array("Imu.orientation_covariance")?,
        angular_velocity: Vector3::read(r)?,
        angular_velocity_covariance: r.f64_array("Imu.angular_velocity_covariance")?,
        linear_acceleration: Vector3::read(r)?,
        linear_acceleration_covariance: r.f64_array("Imu.linear_acceleration_covariance")?,
    }
);

/// `rosgraph_msgs/msg/Clock`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Clock {
    /// Simulated time.
    pub clock: Time,
}
msg!(
    Clock,
    "rosgraph_msgs/msg/Clock",
    |s, w| {
        s.clock.write(w);
    },
    |r| Clock { clock: Time::read(r)? }
);

/// `simulation_interfaces/msg/Result`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SimResult {
    /// One of the `RESULT_*` constants.
    pub result: u8,
    /// Detail.
    pub error_message: String,
}
/// The `uint8` constants of a message, named as the `.msg` names them after `prefix`.
macro_rules! constants {
    ($ty:ident, $prefix:literal, $($name:ident = $v:literal,)*) => {
        impl $ty {
            $(#[doc = concat!("`", $prefix, stringify!($name), "`.")] pub const $name: u8 = $v;)*
        }
    };
}
constants!(
    SimResult,
    "RESULT_",
    FEATURE_UNSUPPORTED = 0,
    OK = 1,
    NOT_FOUND = 2,
    INCORRECT_STATE = 3,
    OPERATION_FAILED = 4,
);
msg!(
    SimResult,
    "simulation_interfaces/msg/Result",
    |s, w| {
        w.u8(s.result);
        w.string(&s.error_message);
    },
    |r| SimResult { result: r.u8("Result.result")?, error_message: r.string("Result.error_message")? }
);

/// `simulation_interfaces/msg/SimulationState`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SimulationState {
    /// One of the `STATE_*` constants.
    pub state: u8,
}
constants!(SimulationState, "STATE_", STOPPED = 0, PLAYING = 1, PAUSED = 2, QUITTING = 3,);
msg!(
    SimulationState,
    "simulation_interfaces/msg/SimulationState",
    |s, w| {
        w.u8(s.state);
    },
    |r| SimulationState { state: r.u8("SimulationState.state")? }
);

/// `simulation_interfaces/msg/SimulatorFeatures`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SimulatorFeatures {
    /// Feature constants.
    pub features: Vec<u16>,
    /// Spawn formats.
    pub spawn_formats: Vec<String>,
    /// Free text.
    pub custom_info: String,
}
impl SimulatorFeatures {
    /// `SIMULATION_RESET`.
    pub const SIMULATION_RESET: u16 = 20;
    /// `SIMULATION_RESET_TIME`.
    pub const SIMULATION_RESET_TIME: u16 = 21;
    /// `SIMULATION_RESET_STATE`.
    pub const SIMULATION_RESET_STATE: u16 = 22;
    /// `SIMULATION_STATE_GETTING`.
    pub const SIMULATION_STATE_GETTING: u16 = 24;
    /// `SIMULATION_STATE_SETTING`.
    pub const SIMULATION_STATE_SETTING: u16 = 25;
    /// `SIMULATION_STATE_PAUSE`.
    pub const SIMULATION_STATE_PAUSE: u16 = 26;
    /// `STEP_SIMULATION_SINGLE`.
    pub const STEP_SIMULATION_SINGLE: u16 = 31;
    /// `STEP_SIMULATION_MULTIPLE`.
    pub const STEP_SIMULATION_MULTIPLE: u16 = 32;
    /// `STEP_SIMULATION_ACTION`.
    pub const STEP_SIMULATION_ACTION: u16 = 33;
}
msg!(
    SimulatorFeatures,
    "simulation_interfaces/msg/SimulatorFeatures",
    |s, w| {
        w.u16_seq(&s.features);
        w.string_seq(&s.spawn_formats);
        w.string(&s.custom_info);
    },
    |r| SimulatorFeatures {
        features: r.u16_seq("SimulatorFeatures.features")?,
        spawn_formats: r.string_seq("SimulatorFeatures.spawn_formats")?,
        custom_info: r.string("SimulatorFeatures.custom_info")?,
    }
);

/// An empty request (`structure_needs_at_least_one_member`, one `uint8`).
macro_rules! empty_request {
    ($ty:ident, $name:literal, $doc:literal) => {
        #[doc = $doc]
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
        pub struct $ty;
        msg!(
            $ty,
            $name,
            |_s, w| {
                w.u8(0);
            },
            |r| {
                r.u8("structure_needs_at_least_one_member")?;
                $ty
            }
        );
    };
}
empty_request!(
    GetSimulatorFeaturesRequest,
    "simulation_interfaces/srv/GetSimulatorFeatures_Request",
    "`simulation_interfaces/srv/GetSimulatorFeatures` request (empty)."
);
empty_request!(
    GetSimulationStateRequest,
    "simulation_interfaces/srv/GetSimulationState_Request",
    "`simulation_interfaces/srv/GetSimulationState` request (empty)."
);

/// `simulation_interfaces/srv/GetSimulatorFeatures` response.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct GetSimulatorFeaturesResponse {
    /// Features.
    pub features: SimulatorFeatures,
}
msg!(
    GetSimulatorFeaturesResponse,
    "simulation_interfaces/srv/GetSimulatorFeatures_Response",
    |s, w| {
        s.features.write(w);
    },
    |r| GetSimulatorFeaturesResponse { features: SimulatorFeatures::read(r)? }
);

/// `simulation_interfaces/srv/GetSimulationState` response.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct GetSimulationStateResponse {
    /// State.
    pub state: SimulationState,
    /// Result.
    pub result: SimResult,
}
msg!(
    GetSimulationStateResponse,
    "simulation_interfaces/srv/GetSimulationState_Response",
    |s, w| {
        s.state.write(w);
        s.result.write(w);
    },
    |r| GetSimulationStateResponse { state: SimulationState::read(r)?, result: SimResult::read(r)? }
);

/// `simulation_interfaces/srv/SetSimulationState` request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SetSimulationStateRequest {
    /// Target state.
    pub state: SimulationState,
}
msg!(
    SetSimulationStateRequest,
    "simulation_interfaces/srv/SetSimulationState_Request",
    |s, w| {
        s.state.write(w);
    },
    |r| SetSimulationStateRequest { state: SimulationState::read(r)? }
);

/// A service response that is only a `simulation_interfaces/msg/Result`.
macro_rules! result_response {
    ($name:ident, $srv:literal, $doc:literal) => {
        #[doc = concat!("`simulation_interfaces/srv/", $srv, "` response.")]
        #[derive(Debug, Clone, PartialEq, Eq, Default)]
        pub struct $name {
            #[doc = $doc]
            pub result: SimResult,
        }
        msg!(
            $name,
            concat!("simulation_interfaces/srv/", $srv, "_Response"),
            |s, w| {
                s.result.write(w);
            },
            |r| $name { result: SimResult::read(r)? }
        );
    };
}
result_response!(
    SetSimulationStateResponse,
    "SetSimulationState",
    "Result (also `ALREADY_IN_TARGET_STATE` 101, `STATE_TRANSITION_ERROR` 102, `INCORRECT_TRANSITION` 103)."
);

/// `simulation_interfaces/srv/ResetSimulation` request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ResetSimulationRequest {
    /// Bit field: `SCOPE_TIME` 1, `SCOPE_STATE` 2, `SCOPE_SPAWNED` 4, `SCOPE_ALL` 255, 0 = all.
    pub scope: u8,
}
msg!(
    ResetSimulationRequest,
    "simulation_interfaces/srv/ResetSimulation_Request",
    |s, w| {
        w.u8(s.scope);
    },
    |r| ResetSimulationRequest { scope: r.u8("ResetSimulation_Request.scope")? }
);

result_response!(ResetSimulationResponse, "ResetSimulation", "Result.");

/// `simulation_interfaces/srv/StepSimulation` request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepSimulationRequest {
    /// Steps to advance (default 1).
    pub steps: u64,
}
impl Default for StepSimulationRequest {
    fn default() -> Self {
        StepSimulationRequest { steps: 1 }
    }
}
msg!(
    StepSimulationRequest,
    "simulation_interfaces/srv/StepSimulation_Request",
    |s, w| {
        w.u64(s.steps);
    },
    |r| StepSimulationRequest { steps: r.u64("StepSimulation_Request.steps")? }
);

result_response!(StepSimulationResponse, "StepSimulation", "Result.");

/// `unique_identifier_msgs/msg/UUID`: a goal id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Uuid {
    /// The 16 bytes.
    pub uuid: [u8; 16],
}
msg!(
    Uuid,
    "unique_identifier_msgs/msg/UUID",
    |s, w| {
        for b in s.uuid {
            w.u8(b);
        }
    },
    |r| {
        let mut uuid = [0u8; 16];
        for b in uuid.iter_mut() {
            *b = r.u8("UUID.uuid")?;
        }
        Uuid { uuid }
    }
);

/// `action_msgs/msg/GoalInfo`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GoalInfo {
    /// The goal's id.
    pub goal_id: Uuid,
    /// When the goal was accepted (in a cancel request: cancel every goal accepted at or before it; 0 = none).
    pub stamp: Time,
}
msg!(
    GoalInfo,
    "action_msgs/msg/GoalInfo",
    |s, w| {
        s.goal_id.write(w);
        s.stamp.write(w);
    },
    |r| GoalInfo { goal_id: Uuid::read(r)?, stamp: Time::read(r)? }
);

/// A CDR `GoalInfo` takes at least this many bytes (16 + 4 + 4).
const GOAL_INFO_BYTES: usize = 24;

/// `action_msgs/msg/GoalStatus`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GoalStatus {
    /// The goal.
    pub goal_info: GoalInfo,
    /// One of the `STATUS_*` constants.
    pub status: i8,
}
impl GoalStatus {
    /// `STATUS_UNKNOWN`.
    pub const UNKNOWN: i8 = 0;
    /// `STATUS_ACCEPTED`.
    pub const ACCEPTED: i8 = 1;
    /// `STATUS_EXECUTING`.
    pub const EXECUTING: i8 = 2;
    /// `STATUS_CANCELING`.
    pub const CANCELING: i8 = 3;
    /// `STATUS_SUCCEEDED`.
    pub const SUCCEEDED: i8 = 4;
    /// `STATUS_CANCELED`.
    pub const CANCELED: i8 = 5;
    /// `STATUS_ABORTED`.
    pub const ABORTED: i8 = 6;
}
msg!(
    GoalStatus,
    "action_msgs/msg/GoalStatus",
    |s, w| {
        s.goal_info.write(w);
        w.u8(s.status as u8);
    },
    |r| GoalStatus { goal_info: GoalInfo::read(r)?, status: r.u8("GoalStatus.status")? as i8 }
);

/// `action_msgs/msg/GoalStatusArray`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct GoalStatusArray {
    /// Every goal the server keeps.
    pub status_list: Vec<GoalStatus>,
}
msg!(
    GoalStatusArray,
    "action_msgs/msg/GoalStatusArray",
    |s, w| {
        w.len(s.status_list.len());
        for g in &s.status_list {
            g.write(w);
        }
    },
    |r| {
        let n = r.count("GoalStatusArray.status_list", GOAL_INFO_BYTES + 1)?;
        GoalStatusArray { status_list: (0..n).map(|_| GoalStatus::read(r)).collect::<Result<_, _>>()? }
    }
);

/// `action_msgs/srv/CancelGoal` request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CancelGoalRequest {
    /// Which goals (zero id: every goal; non-zero stamp: every goal accepted at or before it).
    pub goal_info: GoalInfo,
}
msg!(
    CancelGoalRequest,
    "action_msgs/srv/CancelGoal_Request",
    |s, w| {
        s.goal_info.write(w);
    },
    |r| CancelGoalRequest { goal_info: GoalInfo::read(r)? }
);

/// `action_msgs/srv/CancelGoal` response.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct CancelGoalResponse {
    /// One of the `ERROR_*` constants.
    pub return_code: i8,
    /// The goals that are being cancelled.
    pub goals_canceling: Vec<GoalInfo>,
}
impl CancelGoalResponse {
    /// `ERROR_NONE`.
    pub const ERROR_NONE: i8 = 0;
    /// `ERROR_REJECTED`.
    pub const ERROR_REJECTED: i8 = 1;
    /// `ERROR_UNKNOWN_GOAL_ID`.
    pub const ERROR_UNKNOWN_GOAL_ID: i8 = 2;
    /// `ERROR_GOAL_TERMINATED`.
    pub const ERROR_GOAL_TERMINATED: i8 = 3;
}
msg!(
    CancelGoalResponse,
    "action_msgs/srv/CancelGoal_Response",
    |s, w| {
        w.u8(s.return_code as u8);
        w.len(s.goals_canceling.len());
        for g in &s.goals_canceling {
            g.write(w);
        }
    },
    |r| {
        let return_code = r.u8("CancelGoal_Response.return_code")? as i8;
        let n = r.count("CancelGoal_Response.goals_canceling", GOAL_INFO_BYTES)?;
        CancelGoalResponse {
            return_code,
            goals_canceling: (0..n).map(|_| GoalInfo::read(r)).collect::<Result<_, _>>()?,
        }
    }
);

/// `simulation_interfaces/action/SimulateSteps_Goal`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SimulateStepsGoal {
    /// Steps to advance.
    pub steps: u64,
}
msg!(
    SimulateStepsGoal,
    "simulation_interfaces/action/SimulateSteps_Goal",
    |s, w| {
        w.u64(s.steps);
    },
    |r| SimulateStepsGoal { steps: r.u64("SimulateSteps_Goal.steps")? }
);

/// `simulation_interfaces/action/SimulateSteps_Result`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SimulateStepsResult {
    /// Result.
    pub result: SimResult,
}
msg!(
    SimulateStepsResult,
    "simulation_interfaces/action/SimulateSteps_Result",
    |s, w| {
        s.result.write(w);
    },
    |r| SimulateStepsResult { result: SimResult::read(r)? }
);

/// `simulation_interfaces/action/SimulateSteps_Feedback`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SimulateStepsFeedback {
    /// Steps done.
    pub completed_steps: u64,
    /// Steps still to do (`completed_steps + remaining_steps` = the goal's steps).
    pub remaining_steps: u64,
}
msg!(
    SimulateStepsFeedback,
    "simulation_interfaces/action/SimulateSteps_Feedback",
    |s, w| {
        w.u64(s.completed_steps);
        w.u64(s.remaining_steps);
    },
    |r| SimulateStepsFeedback {
        completed_steps: r.u64("SimulateSteps_Feedback.completed_steps")?,
        remaining_steps: r.u64("SimulateSteps_Feedback.remaining_steps")?,
    }
);

/// `simulation_interfaces/action/SimulateSteps_SendGoal` request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SimulateStepsSendGoalRequest {
    /// The client's id for the goal.
    pub goal_id: Uuid,
    /// The goal.
    pub goal: SimulateStepsGoal,
}
msg!(
    SimulateStepsSendGoalRequest,
    "simulation_interfaces/action/SimulateSteps_SendGoal_Request",
    |s, w| {
        s.goal_id.write(w);
        s.goal.write(w);
    },
    |r| SimulateStepsSendGoalRequest { goal_id: Uuid::read(r)?, goal: SimulateStepsGoal::read(r)? }
);

/// `simulation_interfaces/action/SimulateSteps_SendGoal` response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SimulateStepsSendGoalResponse {
    /// Accepted (then its status and result follow) or rejected.
    pub accepted: bool,
    /// When it was accepted.
    pub stamp: Time,
}
msg!(
    SimulateStepsSendGoalResponse,
    "simulation_interfaces/action/SimulateSteps_SendGoal_Response",
    |s, w| {
        w.bool(s.accepted);
        s.stamp.write(w);
    },
    |r| SimulateStepsSendGoalResponse {
        accepted: r.u8("SimulateSteps_SendGoal_Response.accepted")? != 0,
        stamp: Time::read(r)?,
    }
);

/// `simulation_interfaces/action/SimulateSteps_GetResult` request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SimulateStepsGetResultRequest {
    /// The goal.
    pub goal_id: Uuid,
}
msg!(
    SimulateStepsGetResultRequest,
    "simulation_interfaces/action/SimulateSteps_GetResult_Request",
    |s, w| {
        s.goal_id.write(w);
    },
    |r| SimulateStepsGetResultRequest { goal_id: Uuid::read(r)? }
);

/// `simulation_interfaces/action/SimulateSteps_GetResult` response.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SimulateStepsGetResultResponse {
    /// The goal's final `GoalStatus::*` (`UNKNOWN` for an unknown goal).
    pub status: i8,
    /// Its result.
    pub result: SimulateStepsResult,
}
msg!(
    SimulateStepsGetResultResponse,
    "simulation_interfaces/action/SimulateSteps_GetResult_Response",
    |s, w| {
        w.u8(s.status as u8);
        s.result.write(w);
    },
    |r| SimulateStepsGetResultResponse {
        status: r.u8("SimulateSteps_GetResult_Response.status")? as i8,
        result: SimulateStepsResult::read(r)?,
    }
);

/// `simulation_interfaces/action/SimulateSteps_FeedbackMessage`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SimulateStepsFeedbackMessage {
    /// The goal.
    pub goal_id: Uuid,
    /// Its progress.
    pub feedback: SimulateStepsFeedback,
}
msg!(
    SimulateStepsFeedbackMessage,
    "simulation_interfaces/action/SimulateSteps_FeedbackMessage",
    |s, w| {
        s.goal_id.write(w);
        s.feedback.write(w);
    },
    |r| SimulateStepsFeedbackMessage { goal_id: Uuid::read(r)?, feedback: SimulateStepsFeedback::read(r)? }
);
