//! MCAP recordings in the ROS 2 profile: `cdr` messages with `ros2msg`
//! schemas (the definition text of `ros2/interfaces/`), log and publish
//! times = simulation time, the rosbag2 channel metadata
//! (`offered_qos_profiles`, `topic_type_hash`). Uncompressed chunks: the
//! `mcap` crate's zstd and lz4 features would build C code.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use spherebot_plant::Params;

use crate::cdr::Message;
use crate::error::RecordError;
use crate::idl::Registry;
use crate::mapping::{self, Frames, PlantSample};
use crate::msgs::{Clock, Imu, JointState, Odometry, StringMsg, TfMessage};

/// The recorded topics of robot `NAME`: `/NAME/<topic>`, and `/clock`
/// (global, as `use_sim_time` expects).
pub const TOPICS: [&str; 6] = ["tf", "tf_static", "odom", "joint_states", "imu", "robot_description"];

fn qos_yaml(transient_local: bool) -> String {
    let inf = "    sec: 9223372036\n    nsec: 854775807\n";
    format!(
        "- history: keep_last\n  depth: {}\n  reliability: reliable\n  durability: {}\n  deadline:\n{inf}  lifespan:\n{inf}  \
         liveliness: automatic\n  liveliness_lease_duration:\n{inf}  avoid_ros_namespace_conventions: false\n",
        if transient_local { 1 } else { 10 },
        if transient_local { "transient_local" } else { "volatile" }
    )
}

#[derive(Debug, Clone, Copy)]
struct Channel {
    id: u16,
    seq: u32,
}

/// Writes one MCAP recording of one robot.
pub struct Recorder<W: Write + Seek> {
    writer: mcap::Writer<W>,
    frames: Frames,
    tf: Channel,
    tf_static: Channel,
    odom: Channel,
    joint_states: Channel,
    imu: Channel,
    robot_description: Channel,
    clock: Channel,
    urdf: String,
    started: bool,
}

impl Recorder<BufWriter<File>> {
    /// Create `path` and record robot `name` with the plant parameters `params` (for the URDF).
    pub fn create(path: &Path, name: &str, params: &Params) -> Result<Self, RecordError> {
        let f =
            File::create(path).map_err(|source| RecordError::Create { path: path.display().to_string(), source })?;
        Self::new(BufWriter::new(f), name, params)
    }
}

impl<W: Write + Seek> Recorder<W> {
    /// Record into `w`.
    pub fn new(w: W, name: &str, params: &Params) -> Result<Self, RecordError> {
        let frames = Frames::new(name)?;
        let urdf = crate::urdf::urdf(name, params)?;
        let reg = Registry::builtin()?;
        let mut writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("spherebot-ros2 ", env!("CARGO_PKG_VERSION")))
            .compression(None)
            .create(w)?;
        let mut schemas: BTreeMap<&'static str, u16> = BTreeMap::new();
        let mut channel = |writer: &mut mcap::Writer<W>, topic: String, ty: &'static str, latched: bool| {
            let sid = match schemas.get(ty) {
                Some(id) => *id,
                None => {
                    let id = writer.add_schema(ty, "ros2msg", reg.ros2msg_schema(ty)?.as_bytes())?;
                    schemas.insert(ty, id);
                    id
                }
            };
            let mut meta = BTreeMap::new();
            meta.insert("offered_qos_profiles".to_string(), qos_yaml(latched));
            meta.insert("topic_type_hash".to_string(), reg.type_hash(ty)?.to_string());
            let id = writer.add_channel(sid, &topic, "cdr", &meta)?;
            Ok::<_, RecordError>(Channel { id, seq: 0 })
        };
        let t = |s: &str| format!("/{name}/{s}");
        let tf = channel(&mut writer, t("tf"), TfMessage::TYPE_NAME, false)?;
        let tf_static = channel(&mut writer, t("tf_static"), TfMessage::TYPE_NAME, true)?;
        let odom = channel(&mut writer, t("odom"), Odometry::TYPE_NAME, false)?;
        let joint_states = channel(&mut writer, t("joint_states"), JointState::TYPE_NAME, false)?;
        let imu = channel(&mut writer, t("imu"), Imu::TYPE_NAME, false)?;
        let robot_description = channel(&mut writer, t("robot_description"), StringMsg::TYPE_NAME, true)?;
        let clock = channel(&mut writer, "/clock".to_string(), Clock::TYPE_NAME, false)?;
        Ok(Recorder {
            writer,
            frames,
            tf,
            tf_static,
            odom,
            joint_states,
            imu,
            robot_description,
            clock,
            urdf,
            started: false,
        })
    }

    fn put(writer: &mut mcap::Writer<W>, ch: &mut Channel, time: u64, data: &[u8]) -> Result<(), RecordError> {
        ch.seq = ch.seq.wrapping_add(1);
        writer.write_to_known_channel(
            &mcap::records::MessageHeader { channel_id: ch.id, sequence: ch.seq, log_time: time, publish_time: time },
            data,
        )?;
        Ok(())
    }

    /// Record every topic at the sample's time (and, with the first
    /// sample, `robot_description` and `tf_static`).
    pub fn record(&mut self, s: &PlantSample) -> Result<(), RecordError> {
        let time = mapping::time_ns(s.t).map_err(|_| RecordError::BadTime(s.t))?;
        let tf = mapping::tf(s, &self.frames)?.to_cdr();
        let odom = mapping::odom(s, &self.frames)?.to_cdr();
        let js = mapping::joint_states(s, &self.frames)?.to_cdr();
        let imu = mapping::imu(s, &self.frames)?.to_cdr();
        let clock = mapping::clock(s.t)?.to_cdr();
        if !self.started {
            self.started = true;
            let stamp = mapping::ros_time(s.t)?;
            let d = StringMsg { data: self.urdf.clone() }.to_cdr();
            Self::put(&mut self.writer, &mut self.robot_description, time, &d)?;
            let st = mapping::tf_static(&self.frames, stamp).to_cdr();
            Self::put(&mut self.writer, &mut self.tf_static, time, &st)?;
        }
        Self::put(&mut self.writer, &mut self.clock, time, &clock)?;
        Self::put(&mut self.writer, &mut self.tf, time, &tf)?;
        Self::put(&mut self.writer, &mut self.odom, time, &odom)?;
        Self::put(&mut self.writer, &mut self.joint_states, time, &js)?;
        Self::put(&mut self.writer, &mut self.imu, time, &imu)?;
        Ok(())
    }

    /// Write the summary and index; the file is complete after this.
    pub fn finish(mut self) -> Result<(), RecordError> {
        self.writer.finish()?;
        Ok(())
    }
}
