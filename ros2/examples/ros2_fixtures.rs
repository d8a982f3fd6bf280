//! Writes, as JSON lines on stdout, the type hashes, CDR bytes and wire-format
//! strings that `tests/python/test_ros2_interop.py` checks against rosbags
//! and an independent XXH3. The message values here are mirrored there.

use spherebot_ros2::cdr::Message;
use spherebot_ros2::msgs::*;
use spherebot_ros2::rmw_zenoh::{Attachment, EntityKind, NodeInfo, Qos, TypeInfo};
use spherebot_ros2::Registry;

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn main() {
    let reg = Registry::builtin().expect("definitions parse");
    for t in reg.type_names() {
        let h = reg.type_hash(t).expect("hash");
        println!("{{\"kind\": \"hash\", \"type\": \"{t}\", \"hash\": \"{h}\"}}");
    }
    let stamp = Time { sec: 12, nanosec: 345_678_901 };
    let id = Uuid { uuid: std::array::from_fn(|i| (i * 17) as u8) };
    let header = |f: &str| Header { stamp, frame_id: f.to_string() };
    let ts = TransformStamped {
        header: header("odom"),
        child_frame_id: "robot1/base_link".into(),
        transform: Transform {
            translation: Vector3 { x: 1.5, y: -2.25, z: 0.2 },
            rotation: Quaternion { x: 0.1, y: 0.2, z: 0.3, w: 0.9273618495495703 },
        },
    };
    let mut cov = [0.0; 36];
    for (i, c) in cov.iter_mut().enumerate() {
        *c = i as f64 * 0.5;
    }
    let msgs: Vec<(&str, Vec<u8>)> = vec![
        ("std_msgs/msg/String", StringMsg { data: "hello".into() }.to_cdr()),
        ("std_msgs/msg/String", StringMsg { data: String::new() }.to_cdr()),
        (
            "geometry_msgs/msg/Twist",
            Twist { linear: Vector3 { x: 1.0, y: 2.0, z: 3.0 }, angular: Vector3 { x: -1.0, y: 0.5, z: 1e-300 } }
                .to_cdr(),
        ),
        ("tf2_msgs/msg/TFMessage", TfMessage { transforms: vec![ts.clone(), ts] }.to_cdr()),
        (
            "nav_msgs/msg/Odometry",
            Odometry {
                header: header("odom"),
                child_frame_id: "robot1/base_link".into(),
                pose: PoseWithCovariance {
                    pose: Pose { position: Point { x: 1.0, y: 2.0, z: 0.2 }, orientation: Quaternion::default() },
                    covariance: cov,
                },
                twist: TwistWithCovariance {
                    twist: Twist {
                        linear: Vector3 { x: 0.1, y: 0.0, z: 0.0 },
                        angular: Vector3 { x: 0.0, y: 0.0, z: 0.3 },
                    },
                    covariance: cov,
                },
            }
            .to_cdr(),
        ),
        (
            "sensor_msgs/msg/JointState",
            JointState {
                header: header("robot1/base_link"),
                name: vec!["drive_joint".into(), "steer_joint".into()],
                position: vec![0.5, -0.25],
                velocity: vec![1.0, 2.0],
                effort: vec![1.0, 0.0],
            }
            .to_cdr(),
        ),
        (
            "sensor_msgs/msg/Imu",
            Imu {
                header: header("robot1/imu_link"),
                orientation: Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 },
                orientation_covariance: [0.0; 9],
                angular_velocity: Vector3 { x: 0.1, y: 0.2, z: 0.3 },
                angular_velocity_covariance: [0.0; 9],
                linear_acceleration: Vector3 { x: 0.0, y: 0.0, z: 9.81 },
                linear_acceleration_covariance: [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            }
            .to_cdr(),
        ),
        ("rosgraph_msgs/msg/Clock", Clock { clock: stamp }.to_cdr()),
        (
            "std_msgs/msg/Float64MultiArray",
            Float64MultiArray {
                layout: MultiArrayLayout {
                    dim: vec![MultiArrayDimension { label: "x".into(), size: 2, stride: 2 }],
                    data_offset: 0,
                },
                data: vec![1.0, 0.0],
            }
            .to_cdr(),
        ),
        ("simulation_interfaces/srv/StepSimulation_Request", StepSimulationRequest { steps: 7 }.to_cdr()),
        (
            "simulation_interfaces/srv/StepSimulation_Response",
            StepSimulationResponse { result: SimResult { result: 1, error_message: "ok".into() } }.to_cdr(),
        ),
        (
            "simulation_interfaces/srv/GetSimulatorFeatures_Response",
            GetSimulatorFeaturesResponse {
                features: SimulatorFeatures {
                    features: vec![31, 32, 24],
                    spawn_formats: vec![],
                    custom_info: "spherebot".into(),
                },
            }
            .to_cdr(),
        ),
        (
            "simulation_interfaces/srv/GetSimulationState_Response",
            GetSimulationStateResponse {
                state: SimulationState { state: 2 },
                result: SimResult { result: 1, error_message: String::new() },
            }
            .to_cdr(),
        ),
        ("simulation_interfaces/srv/ResetSimulation_Request", ResetSimulationRequest { scope: 255 }.to_cdr()),
        (
            "action_msgs/msg/GoalStatusArray",
            GoalStatusArray {
                status_list: vec![
                    GoalStatus { goal_info: GoalInfo { goal_id: id, stamp }, status: GoalStatus::EXECUTING },
                    GoalStatus {
                        goal_info: GoalInfo { goal_id: Uuid { uuid: [0xee; 16] }, stamp: Time { sec: 1, nanosec: 2 } },
                        status: GoalStatus::ABORTED,
                    },
                ],
            }
            .to_cdr(),
        ),
        (
            "action_msgs/srv/CancelGoal_Response",
            CancelGoalResponse { return_code: 3, goals_canceling: vec![GoalInfo { goal_id: id, stamp }] }.to_cdr(),
        ),
        (
            "simulation_interfaces/action/SimulateSteps_SendGoal_Request",
            SimulateStepsSendGoalRequest { goal_id: id, goal: SimulateStepsGoal { steps: 1 << 63 } }.to_cdr(),
        ),
        (
            "simulation_interfaces/action/SimulateSteps_SendGoal_Response",
            SimulateStepsSendGoalResponse { accepted: true, stamp }.to_cdr(),
        ),
        (
            "simulation_interfaces/action/SimulateSteps_GetResult_Response",
            SimulateStepsGetResultResponse {
                status: GoalStatus::CANCELED,
                result: SimulateStepsResult {
                    result: SimResult { result: 4, error_message: "canceled after 5 of 9 steps".into() },
                },
            }
            .to_cdr(),
        ),
        (
            "simulation_interfaces/action/SimulateSteps_FeedbackMessage",
            SimulateStepsFeedbackMessage {
                goal_id: id,
                feedback: SimulateStepsFeedback { completed_steps: 5, remaining_steps: 4 },
            }
            .to_cdr(),
        ),
    ];
    for (i, (t, b)) in msgs.iter().enumerate() {
        println!("{{\"kind\": \"cdr\", \"index\": {i}, \"type\": \"{t}\", \"cdr\": \"{}\"}}", hex(b));
    }
    // Wire format.
    let node = NodeInfo {
        domain_id: 0,
        session_id: "8b20917502ee955ac4476e0266340d5c".into(),
        node_id: 0,
        enclave: String::new(),
        namespace: "/".into(),
        name: "talker".into(),
    };
    let ty = TypeInfo::of(&reg, "std_msgs/msg/String").expect("type");
    let tok = node.entity_token(10, EntityKind::Publisher, "/chatter", &ty, &Qos::default_depth(7));
    println!(
        "{{\"kind\": \"token\", \"token\": \"{tok}\", \"gid\": \"{}\"}}",
        hex(&spherebot_ros2::rmw_zenoh::gid(&tok))
    );
    let a = Attachment {
        sequence_number: 1,
        source_timestamp: 1_700_000_000_123_456_789,
        gid: spherebot_ros2::rmw_zenoh::gid(&tok),
    };
    println!("{{\"kind\": \"attachment\", \"bytes\": \"{}\"}}", hex(&a.to_bytes()));
}
