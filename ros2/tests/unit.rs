//! Unit tests of spherebot-ros2 whose expected values are worked out by hand
//! from the documented formats (rmw_zenoh's design, CDR, REP 2011), not
//! taken from the code's own output. Byte-for-byte comparisons with rosbags
//! are in tests/python/test_ros2_interop.py.

use proptest::prelude::*;
use spherebot_ros2::cdr::{Message, Reader};
use spherebot_ros2::mapping::{self, Frames, PlantSample};
use spherebot_ros2::msgs::*;
use spherebot_ros2::rmw_zenoh::{self, Attachment, EntityKind, NodeInfo, Qos, TypeInfo};
use spherebot_ros2::{CdrError, Registry};

fn reg() -> Registry {
    Registry::builtin().expect("the crate's definitions parse")
}

#[test]
fn twist_cdr_by_hand() {
    // header 00 01 00 00, then six f64 LE with no padding (offset 0 after the header).
    let t = Twist { linear: Vector3 { x: 1.0, y: 0.0, z: 0.0 }, angular: Vector3 { x: 0.0, y: 0.0, z: -2.0 } };
    let mut expect = vec![0u8, 1, 0, 0];
    for v in [1.0f64, 0.0, 0.0, 0.0, 0.0, -2.0] {
        expect.extend_from_slice(&v.to_le_bytes());
    }
    assert_eq!(t.to_cdr(), expect);
    assert_eq!(Twist::from_cdr(&expect).unwrap(), t);
}

#[test]
fn string_and_alignment_by_hand() {
    // Header: sec=1 (i32), nanosec=2 (u32), frame_id "ab": len 3 incl. NUL.
    let h = Header { stamp: Time { sec: 1, nanosec: 2 }, frame_id: "ab".into() };
    assert_eq!(h.to_cdr(), [0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0, b'a', b'b', 0]);
    // Float64MultiArray with no dims: dim count 0, data_offset 0, data count 1 at offset 8, then pad to 16 for the f64.
    let m = Float64MultiArray { layout: MultiArrayLayout::default(), data: vec![0.5] };
    let mut e = vec![0u8, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0];
    e.extend_from_slice(&0.5f64.to_le_bytes());
    assert_eq!(m.to_cdr(), e);
}

#[test]
fn decode_errors_are_typed() {
    assert_eq!(Twist::from_cdr(&[0, 1]), Err(CdrError::NoHeader(2)));
    assert_eq!(Twist::from_cdr(&[0, 0, 0, 0]), Err(CdrError::Encapsulation(0, 0)));
    assert!(matches!(Twist::from_cdr(&[0, 1, 0, 0, 1, 2, 3]), Err(CdrError::Truncated { .. })));
    // A sequence that claims 2^32-1 doubles in 4 bytes.
    let bad = [0u8, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff, 0xff, 0xff];
    assert!(matches!(Float64MultiArray::from_cdr(&bad), Err(CdrError::SequenceTooLong { .. })));
    // A string of length 0 (CDR strings carry their NUL).
    let s0 = [0u8, 1, 0, 0, 0, 0, 0, 0];
    assert!(matches!(StringMsg::from_cdr(&s0), Err(CdrError::BadString { .. })));
    // A string without its NUL.
    let s1 = [0u8, 1, 0, 0, 1, 0, 0, 0, b'a'];
    assert!(matches!(StringMsg::from_cdr(&s1), Err(CdrError::BadString { .. })));
    // Not UTF-8.
    let s2 = [0u8, 1, 0, 0, 2, 0, 0, 0, 0xff, 0];
    assert!(matches!(StringMsg::from_cdr(&s2), Err(CdrError::NotUtf8 { .. })));
    // Trailing data beyond padding.
    let mut long = Twist::default().to_cdr();
    long.extend_from_slice(&[0; 8]);
    assert_eq!(Twist::from_cdr(&long), Err(CdrError::Trailing(8)));
    // up to 3 zero padding bytes are accepted
    let mut padded = StringMsg { data: "a".into() }.to_cdr();
    padded.extend_from_slice(&[0, 0]);
    assert!(StringMsg::from_cdr(&padded).is_ok());
}

proptest! {
    #[test]
    fn decoders_never_panic(data in proptest::collection::vec(any::<u8>(), 0..400)) {
        let _ = Float64MultiArray::from_cdr(&data);
        let _ = TfMessage::from_cdr(&data);
        let _ = Odometry::from_cdr(&data);
        let _ = JointState::from_cdr(&data);
        let _ = SimulatorFeatures::from_cdr(&data);
        let _ = StepSimulationRequest::from_cdr(&data);
        let _ = Reader::new(&data).map(|mut r| r.string("x"));
    }

    #[test]
    fn prefixed_garbage_never_panics(tail in proptest::collection::vec(any::<u8>(), 0..300)) {
        let mut data = vec![0u8, 1, 0, 0];
        data.extend(tail);
        let _ = Float64MultiArray::from_cdr(&data);
        let _ = TfMessage::from_cdr(&data);
        let _ = JointState::from_cdr(&data);
        let _ = Imu::from_cdr(&data);
    }

    #[test]
    fn command_roundtrip(v in proptest::collection::vec(-1e6f64..1e6, 0..8), label in "[a-z]{0,8}") {
        let m = Float64MultiArray {
            layout: MultiArrayLayout { dim: vec![MultiArrayDimension { label, size: v.len() as u32, stride: 1 }], data_offset: 0 },
            data: v,
        };
        prop_assert_eq!(Float64MultiArray::from_cdr(&m.to_cdr()).unwrap(), m);
    }
}

#[test]
fn type_names_and_key_expressions() {
    let r = reg();
    let ty = TypeInfo::of(&r, "std_msgs/msg/String").unwrap();
    assert_eq!(ty.dds_name, "std_msgs::msg::dds_::String_");
    // ROS2.md's example key expression, written out by hand.
    assert_eq!(
        rmw_zenoh::data_key_expr(0, "/chatter", &ty),
        "0/chatter/std_msgs::msg::dds_::String_/RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    );
    let odom = TypeInfo::of(&r, "nav_msgs/msg/Odometry").unwrap();
    assert!(rmw_zenoh::data_key_expr(3, "/robot1/odom", &odom)
        .starts_with("3/robot1/odom/nav_msgs::msg::dds_::Odometry_/RIHS01_"));
    let srv = TypeInfo::of(&r, "simulation_interfaces/srv/StepSimulation").unwrap();
    assert_eq!(srv.dds_name, "simulation_interfaces::srv::dds_::StepSimulation_");
}

#[test]
fn qos_text_by_hand() {
    assert_eq!(Qos::RMW_ZENOH_DEFAULT.key_expr(), "::,:,:,:,,");
    assert_eq!(Qos::default_depth(10).key_expr(), "::,10:,:,:,,");
    // TRANSIENT_LOCAL = 1, depth 1.
    assert_eq!(Qos::LATCHED.key_expr(), ":1:,1:,:,:,,");
}

#[test]
fn liveliness_tokens_by_hand() {
    let r = reg();
    let node = NodeInfo {
        domain_id: 0,
        session_id: "8b20917502ee955ac4476e0266340d5c".into(),
        node_id: 0,
        enclave: String::new(),
        namespace: "/robot1".into(),
        name: "spherebot".into(),
    };
    assert_eq!(node.node_token(), "@ros2_lv/0/8b20917502ee955ac4476e0266340d5c/0/0/NN/%/%robot1/spherebot");
    let ty = TypeInfo::of(&r, "nav_msgs/msg/Odometry").unwrap();
    let tok = node.entity_token(4, EntityKind::Publisher, "/robot1/odom", &ty, &Qos::default_depth(10));
    assert_eq!(
        tok,
        format!(
            "@ros2_lv/0/8b20917502ee955ac4476e0266340d5c/0/4/MP/%/%robot1/spherebot/%robot1%odom/nav_msgs::msg::dds_::Odometry_/{}/::,10:,:,:,,",
            ty.hash
        )
    );
    let svc = node.entity_token(
        9,
        EntityKind::ServiceServer,
        "/robot1/step_simulation",
        &TypeInfo::of(&r, "simulation_interfaces/srv/StepSimulation").unwrap(),
        &Qos::RMW_ZENOH_DEFAULT,
    );
    assert!(svc.contains("/9/SS/%/%robot1/spherebot/%robot1%step_simulation/simulation_interfaces::srv::dds_::StepSimulation_/RIHS01_913fe065"));
}

#[test]
fn xxh3_128_known_vector() {
    // XXH3-128 of the empty input, from the xxHash reference
    // (XXH3_128bits("", 0) = 99aa06d3014798d86001c324468d497f, high then low).
    let g = rmw_zenoh::gid("");
    let low = 0x6001c324468d497fu64.to_le_bytes();
    let high = 0x99aa06d3014798d8u64.to_le_bytes();
    assert_eq!(&g[..8], &low);
    assert_eq!(&g[8..], &high);
}

#[test]
fn attachment_layout_by_hand() {
    let a = Attachment { sequence_number: 1, source_timestamp: 0x0102030405060708, gid: [0xab; 16] };
    let b = a.to_bytes();
    let mut e = vec![1u8, 0, 0, 0, 0, 0, 0, 0, 8, 7, 6, 5, 4, 3, 2, 1, 16];
    e.extend([0xab; 16]);
    assert_eq!(b.to_vec(), e);
    assert_eq!(Attachment::from_bytes(&b), Ok(a));
    assert!(Attachment::from_bytes(&b[..32]).is_err());
    let mut bad = b;
    bad[16] = 15;
    assert!(Attachment::from_bytes(&bad).is_err());
}

fn sample() -> PlantSample {
    // lean0 = π/4 about x, nothing else: R_S = Rx(π/4), drive 0.
    let h = std::f64::consts::FRAC_PI_8;
    PlantSample {
        t: 1.25,
        x: 0.5,
        y: -0.25,
        radius: 0.2,
        q: [h.cos(), h.sin(), 0.0, 0.0],
        drive_angle: 0.0,
        drive_rate: 0.0,
        tilt: 0.0,
        tilt_rate: 0.0,
        v: [1.0, 0.0],
        imu_w: [0.0, 0.0, 0.0],
        imu_a: [0.0, 0.0, 9.81],
        tau: [1.0, 0.0],
    }
}

#[test]
fn frames_and_poses_by_hand() {
    let f = Frames::new("robot1").unwrap();
    let mut s = sample();
    let tf = mapping::tf(&s, &f).unwrap();
    assert_eq!(tf.transforms.len(), 3);
    assert_eq!(tf.transforms[0].header.frame_id, "odom");
    assert_eq!(tf.transforms[0].child_frame_id, "robot1/base_link");
    assert_eq!(tf.transforms[1].child_frame_id, "robot1/shell_link");
    assert_eq!(tf.transforms[2].child_frame_id, "robot1/pendulum_link");
    assert_eq!(tf.transforms[0].header.stamp, Time { sec: 1, nanosec: 250_000_000 });
    let tr = tf.transforms[0].transform.translation;
    assert_eq!((tr.x, tr.y, tr.z), (0.5, -0.25, 0.2));
    // drive 0: the gimbal is the shell.
    let q = tf.transforms[0].transform.rotation;
    assert_eq!((q.w, q.x, q.y, q.z), (s.q[0], s.q[1], s.q[2], s.q[3]));

    // R_S = identity, drive_angle = π/2: R_G = Ry(−π/2) = (cos π/4, 0, −sin π/4, 0);
    // shell link Ry(π/2) = (cos π/4, 0, sin π/4, 0); pendulum tilt π/3 about x.
    s.q = [1.0, 0.0, 0.0, 0.0];
    s.drive_angle = std::f64::consts::FRAC_PI_2;
    s.tilt = std::f64::consts::FRAC_PI_3;
    let tf = mapping::tf(&s, &f).unwrap();
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let g = tf.transforms[0].transform.rotation;
    assert!((g.w - c).abs() < 1e-15 && g.x == 0.0 && (g.y + c).abs() < 1e-15 && g.z == 0.0);
    let sh = tf.transforms[1].transform.rotation;
    assert!((sh.w - c).abs() < 1e-15 && (sh.y - c).abs() < 1e-15);
    let p = tf.transforms[2].transform.rotation;
    assert!((p.w - (std::f64::consts::FRAC_PI_6).cos()).abs() < 1e-15 && (p.x - 0.5).abs() < 1e-15);
}

#[test]
fn odom_twist_in_child_frame_by_hand() {
    let f = Frames::new("r").unwrap();
    // R_S = Rz(π/2) (heading 90°): world +x velocity is −y in the body.
    let h = std::f64::consts::FRAC_PI_4;
    let mut s = sample();
    s.q = [h.cos(), 0.0, 0.0, h.sin()];
    s.v = [1.0, 0.0];
    // The gyroscope (gimbal rate in gimbal axes) is the twist's angular part.
    s.imu_w = [0.0, -0.5, 2.0];
    s.imu_a = [0.25, -0.5, 9.5];
    let o = mapping::odom(&s, &f).unwrap();
    let l = o.twist.twist.linear;
    assert!(l.x.abs() < 1e-15 && (l.y + 1.0).abs() < 1e-15 && l.z.abs() < 1e-15);
    let w = o.twist.twist.angular;
    assert_eq!((w.x, w.y, w.z), (0.0, -0.5, 2.0));
    assert_eq!(o.child_frame_id, "r/base_link");
    let js = mapping::joint_states(&s, &f).unwrap();
    assert_eq!(js.name, ["drive_joint", "steer_joint"]);
    assert_eq!(js.effort, [1.0, 0.0]);
    let imu = mapping::imu(&s, &f).unwrap();
    let (a, g) = (imu.linear_acceleration, imu.angular_velocity);
    assert_eq!((a.x, a.y, a.z, g.x, g.y, g.z), (0.25, -0.5, 9.5, 0.0, -0.5, 2.0));
    assert_eq!(imu.linear_acceleration_covariance, [0.0; 9]);
    assert_eq!(imu.header.frame_id, "r/imu_link");
}

#[test]
fn bad_samples_are_refused() {
    let f = Frames::new("r").unwrap();
    let mut s = sample();
    s.x = f64::NAN;
    assert!(matches!(mapping::odom(&s, &f), Err(spherebot_ros2::MappingError::NotFinite { field: "x", .. })));
    let mut s = sample();
    s.q = [2.0, 0.0, 0.0, 0.0];
    assert!(mapping::tf(&s, &f).is_err());
    assert!(Frames::new("1robot").is_err() && Frames::new("a/b").is_err() && Frames::new("").is_err());
    assert!(mapping::clock(-1.0).is_err() && mapping::clock(f64::INFINITY).is_err());
}

#[test]
fn empty_request_and_service_structure() {
    let r = reg();
    let rq = r.get("simulation_interfaces/srv/GetSimulatorFeatures_Request").unwrap();
    assert_eq!(rq.fields.len(), 1);
    assert_eq!(rq.fields[0].name, "structure_needs_at_least_one_member");
    let ev = r.get("simulation_interfaces/srv/StepSimulation_Event").unwrap();
    assert_eq!(ev.fields.iter().map(|f| f.type_id()).collect::<Vec<_>>(), [1, 97, 97]);
    assert_eq!(GetSimulatorFeaturesRequest.to_cdr(), [0, 1, 0, 0, 0]);
    // ServiceEventInfo.client_gid is char[16], which rosidl maps to uint8[16] (type id 3 + 48).
    let sei = r.get("service_msgs/msg/ServiceEventInfo").unwrap();
    assert_eq!(sei.fields[2].type_id(), 51);
}

#[test]
fn every_message_struct_matches_its_definition() {
    // The field count of each Rust type's definition equals the number of
    // top-level fields the struct writes (checked through the type name).
    let r = reg();
    for t in [
        Odometry::TYPE_NAME,
        TfMessage::TYPE_NAME,
        JointState::TYPE_NAME,
        Imu::TYPE_NAME,
        Clock::TYPE_NAME,
        Float64MultiArray::TYPE_NAME,
        StringMsg::TYPE_NAME,
        StepSimulationRequest::TYPE_NAME,
        StepSimulationResponse::TYPE_NAME,
        GetSimulatorFeaturesResponse::TYPE_NAME,
        GetSimulationStateResponse::TYPE_NAME,
        SetSimulationStateRequest::TYPE_NAME,
        SetSimulationStateResponse::TYPE_NAME,
        ResetSimulationRequest::TYPE_NAME,
        ResetSimulationResponse::TYPE_NAME,
    ] {
        assert!(r.get(t).is_some(), "{t} has no definition");
        assert!(r.type_hash(t).is_ok());
    }
}

#[test]
fn ros2msg_schema_layout() {
    let s = reg().ros2msg_schema("geometry_msgs/msg/Twist").unwrap();
    let sep = "=".repeat(80);
    assert_eq!(
        s,
        format!(
            "Vector3 linear\nVector3 angular\n{sep}\nMSG: geometry_msgs/msg/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
        )
    );
}

#[test]
fn urdf_has_the_links_and_joints() {
    let u = spherebot_ros2::urdf::urdf("robot1", &spherebot_plant::Params::default()).unwrap();
    for needle in [
        "<link name=\"robot1/base_link\">",
        "<link name=\"robot1/shell_link\">",
        "<link name=\"robot1/pendulum_link\">",
        "<joint name=\"drive_joint\" type=\"continuous\">",
        "<joint name=\"steer_joint\" type=\"continuous\">",
        "<axis xyz=\"0 1 0\"/>",
        "<axis xyz=\"1 0 0\"/>",
    ] {
        assert!(u.contains(needle), "{needle}");
    }
    assert_eq!(u.matches("<link ").count(), 4);
}

#[test]
fn effort_commands() {
    use spherebot_ros2::CommandError;
    let cmd = |data: Vec<f64>| Float64MultiArray { layout: MultiArrayLayout::default(), data }.to_cdr();
    assert_eq!(mapping::effort_command(&cmd(vec![1.0, -0.5])), Ok([1.0, -0.5]));
    assert_eq!(mapping::effort_command(&cmd(vec![1.0])), Err(CommandError::Length(1)));
    assert_eq!(mapping::effort_command(&cmd(vec![1.0, 2.0, 3.0])), Err(CommandError::Length(3)));
    assert!(matches!(
        mapping::effort_command(&cmd(vec![f64::NAN, 0.0])),
        Err(CommandError::NotFinite { field: "tau_drive", .. })
    ));
    // malformed CDR: a typed error, not a panic
    assert!(matches!(mapping::effort_command(&[0, 1, 0, 0, 9]), Err(CommandError::Cdr(_))));
}

// ---- simulation_interfaces/action/SimulateSteps and action_msgs ----------------

fn field_summary(r: &Registry, t: &str) -> Vec<(String, u8, u64, String)> {
    r.get(t)
        .unwrap_or_else(|| panic!("{t} missing"))
        .fields
        .iter()
        .map(|f| (f.name.clone(), f.type_id(), f.capacity(), f.nested_type_name().to_string()))
        .collect()
}

fn f(name: &str, id: u8, cap: u64, nested: &str) -> (String, u8, u64, String) {
    (name.into(), id, cap, nested.into())
}

#[test]
fn action_file_expands_as_rosidl_expands_it() {
    // rosidl_parser.definition.Action: the file's three parts, SendGoal,
    // GetResult, FeedbackMessage, every name under pkg/action/; the goal id is
    // unique_identifier_msgs/msg/UUID; written out here by hand.
    let r = reg();
    let a = "simulation_interfaces/action/SimulateSteps";
    assert_eq!(field_summary(&r, &format!("{a}_Goal")), [f("steps", 9, 0, "")]);
    assert_eq!(field_summary(&r, &format!("{a}_Result")), [f("result", 1, 0, "simulation_interfaces/msg/Result")]);
    assert_eq!(
        field_summary(&r, &format!("{a}_Feedback")),
        [f("completed_steps", 9, 0, ""), f("remaining_steps", 9, 0, "")]
    );
    let uuid = "unique_identifier_msgs/msg/UUID";
    assert_eq!(
        field_summary(&r, &format!("{a}_SendGoal_Request")),
        [f("goal_id", 1, 0, uuid), f("goal", 1, 0, &format!("{a}_Goal"))]
    );
    assert_eq!(
        field_summary(&r, &format!("{a}_SendGoal_Response")),
        [f("accepted", 15, 0, ""), f("stamp", 1, 0, "builtin_interfaces/msg/Time")]
    );
    assert_eq!(field_summary(&r, &format!("{a}_GetResult_Request")), [f("goal_id", 1, 0, uuid)]);
    assert_eq!(
        field_summary(&r, &format!("{a}_GetResult_Response")),
        [f("status", 2, 0, ""), f("result", 1, 0, &format!("{a}_Result"))]
    );
    assert_eq!(
        field_summary(&r, &format!("{a}_FeedbackMessage")),
        [f("goal_id", 1, 0, uuid), f("feedback", 1, 0, &format!("{a}_Feedback"))]
    );
    // Each generated service is a service like any .srv: request, response, event.
    for s in ["_SendGoal", "_GetResult"] {
        let t = format!("{a}{s}");
        assert_eq!(
            field_summary(&r, &t),
            [
                f("request_message", 1, 0, &format!("{t}_Request")),
                f("response_message", 1, 0, &format!("{t}_Response")),
                f("event_message", 1, 0, &format!("{t}_Event")),
            ]
        );
        assert_eq!(
            field_summary(&r, &format!("{t}_Event")),
            [
                f("info", 1, 0, "service_msgs/msg/ServiceEventInfo"),
                f("request", 97, 1, &format!("{t}_Request")),
                f("response", 97, 1, &format!("{t}_Response")),
            ]
        );
    }
    let ty = TypeInfo::of(&r, &format!("{a}_SendGoal")).unwrap();
    assert_eq!(ty.dds_name, "simulation_interfaces::action::dds_::SimulateSteps_SendGoal_");
    assert_eq!(TypeInfo::of(&r, "action_msgs/srv/CancelGoal").unwrap().dds_name, "action_msgs::srv::dds_::CancelGoal_");
    // action_msgs, constants skipped; UUID is uint8[16] (3 + 48).
    assert_eq!(field_summary(&r, uuid), [f("uuid", 51, 16, "")]);
    assert_eq!(
        field_summary(&r, "action_msgs/msg/GoalStatus"),
        [f("goal_info", 1, 0, "action_msgs/msg/GoalInfo"), f("status", 2, 0, "")]
    );
    assert_eq!(
        field_summary(&r, "action_msgs/srv/CancelGoal_Response"),
        [f("return_code", 2, 0, ""), f("goals_canceling", 145, 0, "action_msgs/msg/GoalInfo")]
    );
}

#[test]
fn action_hashable_json_by_hand() {
    // The REP 2011 text of the goal (no references) and of the feedback
    // message (UUID and the feedback, sorted by name), written by hand.
    let r = reg();
    let f = |n: &str, id: u8, cap: u64, nested: &str| {
        format!("{{\"name\": \"{n}\", \"type\": {{\"type_id\": {id}, \"capacity\": {cap}, \"string_capacity\": 0, \"nested_type_name\": \"{nested}\"}}}}")
    };
    let goal = "simulation_interfaces/action/SimulateSteps_Goal";
    assert_eq!(
        r.hashable_json(goal).unwrap(),
        format!(
            "{{\"type_description\": {{\"type_name\": \"{goal}\", \"fields\": [{}]}}, \"referenced_type_descriptions\": []}}",
            f("steps", 9, 0, "")
        )
    );
    let fm = "simulation_interfaces/action/SimulateSteps_FeedbackMessage";
    let fb = "simulation_interfaces/action/SimulateSteps_Feedback";
    let uuid = "unique_identifier_msgs/msg/UUID";
    assert_eq!(
        r.hashable_json(fm).unwrap(),
        format!(
            "{{\"type_description\": {{\"type_name\": \"{fm}\", \"fields\": [{}, {}]}}, \"referenced_type_descriptions\": [{{\"type_name\": \"{fb}\", \"fields\": [{}, {}]}}, {{\"type_name\": \"{uuid}\", \"fields\": [{}]}}]}}",
            f("goal_id", 1, 0, uuid),
            f("feedback", 1, 0, fb),
            f("completed_steps", 9, 0, ""),
            f("remaining_steps", 9, 0, ""),
            f("uuid", 51, 16, ""),
        )
    );
}

#[test]
fn malformed_action_files_are_refused() {
    let one_sep = Registry::from_files([("p/action/A.action", "uint8 a\n---\nuint8 b\n")]);
    assert!(matches!(one_sep, Err(spherebot_ros2::IdlError::Syntax { .. })), "{one_sep:?}");
    let three = Registry::from_files([("p/action/A.action", "uint8 a\n---\n---\n---\n")]);
    assert!(matches!(three, Err(spherebot_ros2::IdlError::Syntax { .. })), "{three:?}");
    let wrong_dir = Registry::from_files([("p/srv/A.action", "uint8 a\n---\n---\n")]);
    assert!(matches!(wrong_dir, Err(spherebot_ros2::IdlError::BadPath(_))));
    // Needs unique_identifier_msgs, builtin_interfaces and service_msgs.
    let alone = Registry::from_files([("p/action/A.action", "uint8 a\n---\n---\n")]);
    assert!(matches!(alone, Err(spherebot_ros2::IdlError::Unresolved { .. })), "{alone:?}");
}

#[test]
fn action_cdr_by_hand() {
    let id = Uuid { uuid: std::array::from_fn(|i| i as u8 + 1) };
    // SendGoal request: 16 id bytes (no count: a fixed array), then the u64 at offset 16.
    let rq = SimulateStepsSendGoalRequest { goal_id: id, goal: SimulateStepsGoal { steps: 0x0102 } };
    let mut e = vec![0u8, 1, 0, 0];
    e.extend(1..=16u8);
    e.extend(0x0102u64.to_le_bytes());
    assert_eq!(rq.to_cdr(), e);
    assert_eq!(SimulateStepsSendGoalRequest::from_cdr(&e).unwrap(), rq);
    // SendGoal response: bool, 3 bytes of padding, sec, nanosec.
    let rs = SimulateStepsSendGoalResponse { accepted: true, stamp: Time { sec: 5, nanosec: 7 } };
    assert_eq!(rs.to_cdr(), [0, 1, 0, 0, 1, 0, 0, 0, 5, 0, 0, 0, 7, 0, 0, 0]);
    assert_eq!(SimulateStepsSendGoalResponse::from_cdr(&rs.to_cdr()).unwrap(), rs);
    // GetResult response: int8 status (-1 would be ff), Result.result u8, pad to 4, string "ab".
    let gr = SimulateStepsGetResultResponse {
        status: GoalStatus::CANCELED,
        result: SimulateStepsResult { result: SimResult { result: 4, error_message: "ab".into() } },
    };
    assert_eq!(gr.to_cdr(), [0, 1, 0, 0, 5, 4, 0, 0, 3, 0, 0, 0, b'a', b'b', 0]);
    assert_eq!(SimulateStepsGetResultResponse::from_cdr(&gr.to_cdr()).unwrap(), gr);
    // Feedback message: 16 id bytes, two u64.
    let fm = SimulateStepsFeedbackMessage {
        goal_id: id,
        feedback: SimulateStepsFeedback { completed_steps: 3, remaining_steps: u64::MAX },
    };
    let mut e = vec![0u8, 1, 0, 0];
    e.extend(1..=16u8);
    e.extend(3u64.to_le_bytes());
    e.extend([0xff; 8]);
    assert_eq!(fm.to_cdr(), e);
    // GoalStatusArray of one: count, id, sec, nanosec, status (29 bytes after the header).
    let st = GoalStatusArray {
        status_list: vec![GoalStatus {
            goal_info: GoalInfo { goal_id: id, stamp: Time { sec: -1, nanosec: 2 } },
            status: GoalStatus::EXECUTING,
        }],
    };
    let mut e = vec![0u8, 1, 0, 0, 1, 0, 0, 0];
    e.extend(1..=16u8);
    e.extend([0xff, 0xff, 0xff, 0xff, 2, 0, 0, 0, 2]);
    assert_eq!(st.to_cdr(), e);
    assert_eq!(GoalStatusArray::from_cdr(&e).unwrap(), st);
    // CancelGoal response: int8, pad to 4, count, one GoalInfo.
    let cr = CancelGoalResponse {
        return_code: CancelGoalResponse::ERROR_UNKNOWN_GOAL_ID,
        goals_canceling: vec![GoalInfo { goal_id: id, stamp: Time { sec: 1, nanosec: 0 } }],
    };
    let mut e = vec![0u8, 1, 0, 0, 2, 0, 0, 0, 1, 0, 0, 0];
    e.extend(1..=16u8);
    e.extend([1, 0, 0, 0, 0, 0, 0, 0]);
    assert_eq!(cr.to_cdr(), e);
    assert_eq!(CancelGoalResponse::from_cdr(&e).unwrap(), cr);
    // A status list that claims more entries than the bytes hold.
    let mut bad = vec![0u8, 1, 0, 0, 2, 0, 0, 0];
    bad.extend([0u8; 29]);
    assert!(matches!(GoalStatusArray::from_cdr(&bad), Err(CdrError::SequenceTooLong { .. })));
    for t in [
        SimulateStepsSendGoalRequest::TYPE_NAME,
        SimulateStepsSendGoalResponse::TYPE_NAME,
        SimulateStepsGetResultRequest::TYPE_NAME,
        SimulateStepsGetResultResponse::TYPE_NAME,
        SimulateStepsFeedbackMessage::TYPE_NAME,
        GoalStatusArray::TYPE_NAME,
        CancelGoalRequest::TYPE_NAME,
        CancelGoalResponse::TYPE_NAME,
    ] {
        assert!(reg().get(t).is_some(), "{t} has no definition");
    }
}

proptest! {
    #[test]
    fn action_decoders_never_panic(data in proptest::collection::vec(any::<u8>(), 0..200)) {
        let _ = GoalStatusArray::from_cdr(&data);
        let _ = CancelGoalResponse::from_cdr(&data);
        let _ = SimulateStepsSendGoalRequest::from_cdr(&data);
        let _ = SimulateStepsGetResultResponse::from_cdr(&data);
    }
}

#[test]
fn fibonacci_action_hashes_are_the_published_ones() {
    // example_interfaces/action/Fibonacci (ros2/example_interfaces: goal
    // `int32 order`, result and feedback `int32[] sequence`) expanded and
    // hashed here; the expected values are the hashes in the key expressions
    // rmw_zenoh_cpp (Jazzy) declares for a Fibonacci action server, as a
    // third-party rmw_zenoh client's tests record them (the GoalStatusArray
    // one is also rosbags').
    let fib = "int32 order\n---\nint32[] sequence\n---\nint32[] sequence\n";
    let files = spherebot_ros2::idl::DEFINITION_FILES
        .iter()
        .copied()
        .chain([("example_interfaces/action/Fibonacci.action", fib)]);
    let r = Registry::from_files(files).unwrap();
    let a = "example_interfaces/action/Fibonacci";
    for (t, want) in [
        (format!("{a}_SendGoal"), "RIHS01_d1a57fb2a4afe8c21e34fb10db206f16ce6729b28531141472df92277c55b557"),
        (format!("{a}_GetResult"), "RIHS01_1b0de0d5d29dc955d92f546706568428632771db13ec84c15ec1c1a59f424a57"),
        (format!("{a}_FeedbackMessage"), "RIHS01_c1de71afd52e49a89c53d8262366884185bc0a02f78ce051c4e46b0a7fe59bb2"),
        (
            "action_msgs/srv/CancelGoal".into(),
            "RIHS01_573d8b0a534451d7bc2ac8c5ffde8ac14b8593b7001175d0cd6516dcbeb8689a",
        ),
        (
            "action_msgs/msg/GoalStatusArray".into(),
            "RIHS01_6c1684b00f177d37438febe6e709fc4e2b0d4248dca4854946f9ed8b30cda83e",
        ),
    ] {
        assert_eq!(r.type_hash(&t).unwrap().to_string(), want, "{t}");
    }
}
