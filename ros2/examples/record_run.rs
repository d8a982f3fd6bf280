//! `record_run OUT.mcap OUT.csv DURATION`: runs paper-fig3 with the plant
//! library for DURATION s, records every output row to OUT.mcap (robot
//! `robot1`) and writes t, x, y, q_w, q_x, q_y, q_z, drive_angle as the
//! hex bits of each f64 to OUT.csv, for `tests/python/test_ros2_interop.py`.

use std::io::Write;

use spherebot_plant::Scenario;
use spherebot_ros2::{PlantSample, Recorder};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let [_, mcap, csv, dur] = args.as_slice() else {
        return Err("usage: record_run OUT.mcap OUT.csv DURATION".into());
    };
    let mut sc = Scenario::builtin("paper-fig3").ok_or("no paper-fig3")?;
    sc.duration = dur.parse()?;
    let mut rec = Recorder::create(std::path::Path::new(mcap), "robot1", &sc.params)?;
    let mut out = std::io::BufWriter::new(std::fs::File::create(csv)?);
    writeln!(out, "t,x,y,q_w,q_x,q_y,q_z,drive_angle")?;
    let mut err = None;
    let radius = sc.params.R;
    sc.run(
        |t, o| {
            let s = PlantSample::from_outputs(t, o, radius);
            if err.is_none() {
                if let Err(e) = rec.record(&s) {
                    err = Some(e);
                }
            }
            let vals = [t, s.x, s.y, s.q[0], s.q[1], s.q[2], s.q[3], s.drive_angle];
            let line: Vec<String> = vals.iter().map(|v| format!("{:016x}", v.to_bits())).collect();
            let _ = writeln!(out, "{}", line.join(","));
        },
        |_| {},
    )?;
    if let Some(e) = err {
        return Err(e.into());
    }
    rec.finish()?;
    Ok(())
}
