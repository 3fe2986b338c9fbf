//! Flight plans a ground station loads: a mission's measurement poses, in flight order,
//! as a QGroundControl `.plan` file (JSON) and as QGC WPL 110 waypoint text. Each pose is
//! a `MAV_CMD_NAV_WAYPOINT` at its height above home, followed by a camera trigger
//! (`MAV_CMD_IMAGE_START_CAPTURE`, one image); home is the ground below the first pose.
//! The poses reach WGS-84 through the run's [`GeoReference`] (`geo`).

use crate::AlError;
use ipp_core::fsutil::write_atomic;
use ipp_core::{GeoReference, Pose};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

/// `MAV_CMD_NAV_WAYPOINT`: fly to a position.
const NAV_WAYPOINT: u16 = 16;
/// `MAV_CMD_IMAGE_START_CAPTURE`: take images (here one).
const IMAGE_START_CAPTURE: u16 = 2000;
/// `MAV_FRAME_GLOBAL`: WGS-84 latitude, longitude, altitude above mean sea level.
const FRAME_GLOBAL: u8 = 0;
/// `MAV_FRAME_MISSION`: a command without a position.
const FRAME_MISSION: u8 = 2;
/// `MAV_FRAME_GLOBAL_RELATIVE_ALT`: WGS-84 latitude, longitude, altitude above home.
const FRAME_GLOBAL_RELATIVE_ALT: u8 = 3;
/// `MAV_TYPE_QUADROTOR`, the vehicle a `.plan` is written for.
const QUADROTOR: u8 = 2;
/// `MAV_AUTOPILOT_GENERIC`: any MAVLink autopilot.
const GENERIC_AUTOPILOT: u8 = 0;

/// The WGS-84 home position of a mission whose first pose is `first`: the ground below it.
fn home(geo: &GeoReference, first: &Pose) -> [f64; 3] {
    geo.to_wgs84(&Pose::new(first.x, first.y, 0.0))
}

/// The mission `poses` as a QGroundControl `.plan` document, flown at `speed` m/s.
#[must_use]
pub fn qgc_plan(poses: &[Pose], geo: &GeoReference, speed: f64) -> Value {
    let mut items = Vec::with_capacity(2 * poses.len());
    for pose in poses {
        let [lat, lon, _] = geo.to_wgs84(pose);
        let id = items.len() + 1;
        items.push(json!({
            "type": "SimpleItem",
            "command": NAV_WAYPOINT,
            "frame": FRAME_GLOBAL_RELATIVE_ALT,
            "doJumpId": id,
            "autoContinue": true,
            "AltitudeMode": 1,
            "Altitude": pose.z,
            "AMSLAltAboveTerrain": null,
            "params": [0, 0, 0, null, lat, lon, pose.z],
        }));
        items.push(json!({
            "type": "SimpleItem",
            "command": IMAGE_START_CAPTURE,
            "frame": FRAME_MISSION,
            "doJumpId": id + 1,
            "autoContinue": true,
            "params": [0, 0, 1, 0, 0, 0, 0],
        }));
    }
    let home = poses.first().map_or(geo.origin, |p| home(geo, p));
    json!({
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "version": 2,
            "firmwareType": GENERIC_AUTOPILOT,
            "vehicleType": QUADROTOR,
            "cruiseSpeed": speed,
            "hoverSpeed": speed,
            "plannedHomePosition": home,
            "items": items,
        },
        "geoFence": { "version": 2, "circles": [], "polygons": [] },
        "rallyPoints": { "version": 2, "points": [] },
    })
}

/// The mission `poses` as QGC WPL 110 text: home (item 0, absolute altitude), then each
/// waypoint and its camera trigger.
#[must_use]
pub fn wpl(poses: &[Pose], geo: &GeoReference) -> String {
    let mut text = String::from("QGC WPL 110\n");
    let mut line = |seq: usize, current: u8, frame: u8, command: u16, p: [f64; 7]| {
        let [p1, p2, p3, p4, x, y, z] = p;
        let _ = writeln!(
            text,
            "{seq}\t{current}\t{frame}\t{command}\t{p1}\t{p2}\t{p3}\t{p4}\t{x:.8}\t{y:.8}\t{z:.3}\t1"
        );
    };
    let [lat, lon, alt] = poses.first().map_or(geo.origin, |p| home(geo, p));
    line(
        0,
        1,
        FRAME_GLOBAL,
        NAV_WAYPOINT,
        [0.0, 0.0, 0.0, 0.0, lat, lon, alt],
    );
    for (i, pose) in poses.iter().enumerate() {
        let [lat, lon, _] = geo.to_wgs84(pose);
        let wp = [0.0, 0.0, 0.0, 0.0, lat, lon, pose.z];
        line(2 * i + 1, 0, FRAME_GLOBAL_RELATIVE_ALT, NAV_WAYPOINT, wp);
        let trigger = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
        line(2 * i + 2, 0, FRAME_MISSION, IMAGE_START_CAPTURE, trigger);
    }
    text
}

/// Writes `<stem>.plan` and `<stem>.waypoints` of `poses` into `dir` (`flight` after a
/// mission, `plan` / `open_loop_plan` before a real flight).
pub fn write_flight_plans(
    dir: &Path,
    stem: &str,
    poses: &[Pose],
    geo: &GeoReference,
    speed: f64,
) -> Result<(), AlError> {
    let plan = dir.join(format!("{stem}.plan"));
    write_atomic(&plan, |w| {
        serde_json::to_writer_pretty(w, &qgc_plan(poses, geo, speed)).map_err(Into::into)
    })
    .map_err(|e| AlError::io(&plan, e))?;
    let waypoints = dir.join(format!("{stem}.waypoints"));
    write_atomic(&waypoints, |w| w.write_all(wpl(poses, geo).as_bytes()))
        .map_err(|e| AlError::io(&waypoints, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geo() -> GeoReference {
        GeoReference {
            origin: [50.7, 7.1, 60.0],
            heading_deg: 0.0,
        }
    }

    #[test]
    fn a_plan_holds_a_waypoint_and_a_trigger_per_pose_in_wgs84() {
        let poses = [Pose::new(30.0, 30.0, 30.0), Pose::new(80.0, 30.0, 30.0)];
        let plan = qgc_plan(&poses, &geo(), 2.0);
        assert_eq!(plan["fileType"], "Plan");
        let mission = &plan["mission"];
        assert_eq!(mission["version"], 2);
        assert_eq!(mission["hoverSpeed"], 2.0);
        let items = mission["items"].as_array().unwrap();
        assert_eq!(items.len(), 4);
        let [lat, lon, _] = geo().to_wgs84(&poses[1]);
        let second = &items[2];
        assert_eq!(second["command"], 16);
        assert_eq!(second["frame"], 3);
        assert_eq!(second["doJumpId"], 3);
        assert_eq!(second["params"][4], lat);
        assert_eq!(second["params"][5], lon);
        assert_eq!(second["params"][6], 30.0);
        assert_eq!(items[3]["command"], 2000);
        assert_eq!(items[3]["params"][2], 1, "one image per trigger");
        // Home: the ground below the first pose, above the ellipsoid by the origin's altitude.
        let home = mission["plannedHomePosition"].as_array().unwrap();
        assert!((home[2].as_f64().unwrap() - 60.0).abs() < 0.01, "{home:?}");
        // The second pose lies 50 m east of the first.
        assert!(second["params"][5].as_f64().unwrap() > items[0]["params"][5].as_f64().unwrap());
    }

    /// The waypoint file read back by MAVLink's own parser (pymavlink's `mavwp`, in the
    /// repository's venv): each item's sequence, frame, command and position as written.
    #[test]
    fn mavlinks_waypoint_parser_reads_our_file() {
        let python = std::env::var_os("IPP_PYTHON").map_or_else(
            || Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.venv/bin/python"),
            std::path::PathBuf::from,
        );
        let has_parser = std::process::Command::new(&python)
            .args(["-c", "import pymavlink.mavwp"])
            .output()
            .is_ok_and(|o| o.status.success());
        if !has_parser {
            // `make test` installs it (scripts/torch-env.sh): in CI a missing parser is a
            // broken setup, not a reason to pass.
            assert!(
                std::env::var_os("CI").is_none(),
                "CI is set but {} has no pymavlink",
                python.display()
            );
            eprintln!(
                "skipping the pymavlink check: {} has no pymavlink",
                python.display()
            );
            return;
        }
        let poses = [Pose::new(30.0, 30.0, 30.0), Pose::new(80.0, 45.0, 35.0)];
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("flight.waypoints");
        std::fs::write(&path, wpl(&poses, &geo())).unwrap();
        let script = "import sys\nfrom pymavlink import mavwp\nw = mavwp.MAVWPLoader()\nn = w.load(sys.argv[1])\nprint(n)\nfor i in range(n):\n    p = w.wp(i)\n    print(p.seq, p.frame, p.command, repr(p.x), repr(p.y), repr(p.z))\n";
        let out = std::process::Command::new(&python)
            .args(["-c", script])
            .arg(&path)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{text}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0], "5",
            "home, then a waypoint and a trigger per pose"
        );
        let item = |i: usize| lines[1 + i].split(' ').collect::<Vec<_>>();
        assert_eq!(item(0)[..3], ["0", "0", "16"]);
        assert_eq!(item(3)[..3], ["3", "3", "16"]);
        assert_eq!(item(4)[..3], ["4", "2", "2000"]);
        let [lat, lon, _] = geo().to_wgs84(&poses[1]);
        let float = |s: &str| s.parse::<f64>().unwrap();
        assert!((float(item(3)[3]) - lat).abs() < 1e-7, "{:?}", item(3));
        assert!((float(item(3)[4]) - lon).abs() < 1e-7, "{:?}", item(3));
        assert!((float(item(3)[5]) - 35.0).abs() < 1e-3, "{:?}", item(3));
    }

    #[test]
    fn waypoint_text_is_qgc_wpl_110() {
        let poses = [Pose::new(30.0, 30.0, 30.0)];
        let text = wpl(&poses, &geo());
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "QGC WPL 110");
        assert_eq!(lines.len(), 1 + 3);
        for line in &lines[1..] {
            assert_eq!(line.split('\t').count(), 12, "{line}");
        }
        let home: Vec<&str> = lines[1].split('\t').collect();
        assert_eq!((home[0], home[1], home[2], home[3]), ("0", "1", "0", "16"));
        let waypoint: Vec<&str> = lines[2].split('\t').collect();
        assert_eq!(
            (waypoint[2], waypoint[3], waypoint[10]),
            ("3", "16", "30.000")
        );
        let trigger: Vec<&str> = lines[3].split('\t').collect();
        assert_eq!((trigger[2], trigger[3]), ("2", "2000"));
    }
}
