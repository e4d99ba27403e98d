//! The multi-obstacle course's config (`lure eval course`, `configs/course.toml`): the course's layout
//! and the synthetic person who runs it.

use super::{ConfigFile, in_range};
use serde::{Deserialize, Serialize};

/// The course: the robot starts at the origin facing +x; tires along +x, then a box. Positions are (x, y)
/// in m from the start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CourseConfig {
    /// Laps run in a row, no reset between them. Default 5.
    pub laps: u32,
    /// Tire centres on the x axis, m. Default [2.0, 4.2, 6.4].
    pub tires_along_m: Vec<f32>,
    /// Tire size, m. Defaults 0.3, 0.12, 0.2.
    pub tire_outer_radius_m: f32,
    pub tire_width_m: f32,
    pub tire_height_m: f32,
    /// The box's centre, m, and its facing (the direction it is jumped in), rad. Defaults [8.7, -1.5], -0.785:
    /// 2.1 m ahead of where the zigzag ends, along the heading it ends in (the data set's zigzag path leaves
    /// the last tire at 45 degrees; its jump-over starts square to the box, 1.8-2.4 m before it).
    pub box_m: [f32; 2],
    pub box_yaw_rad: f32,
    /// The box's size: along, across, height, m. Default [0.3, 1.0, 0.12].
    pub box_size_m: [f32; 3],
    /// Whose style the person has. Default "1".
    pub subject: String,
    /// The person's walking speed between stations, m/s. Default 1.2.
    pub walk_mps: f32,
    /// Where the person stands for zigzag and for jump over, m. Defaults [8.15, -1.2], [10.95, -2.8] (past
    /// the box, 2.5 m on and 0.7 m aside, as in the data set).
    pub zigzag_station_m: [f32; 2],
    pub jump_station_m: [f32; 2],
    /// The way back to the start: the points the person sends the robot to by "go there", one after the
    /// other, before the start itself (clear of the tires), m. Default [[5.5, -2.6]].
    pub return_via_m: Vec<[f32; 2]>,
    /// The robot has done a segment when this close to its end point, m. Default 0.5.
    pub arrived_m: f32,
    /// How long the person holds "stop" before the next command, s. Default 2.
    pub stop_hold_s: f32,
    /// After the robot stands up, the wait before the first lap, s. Default 1.
    pub start_wait_s: f32,
    /// The person gives up on a segment after this long, s. Default 30.
    pub timeout_s: f32,
}

impl Default for CourseConfig {
    fn default() -> Self {
        Self {
            laps: 5,
            tires_along_m: vec![2.0, 4.2, 6.4],
            tire_outer_radius_m: 0.3,
            tire_width_m: 0.12,
            tire_height_m: 0.2,
            box_m: [8.7, -1.5],
            box_yaw_rad: -0.785,
            box_size_m: [0.3, 1.0, 0.12],
            subject: "1".into(),
            walk_mps: 1.2,
            zigzag_station_m: [8.15, -1.2],
            jump_station_m: [10.95, -2.8],
            return_via_m: vec![[5.5, -2.6]],
            arrived_m: 0.5,
            stop_hold_s: 2.0,
            start_wait_s: 1.0,
            timeout_s: 30.0,
        }
    }
}

impl ConfigFile for CourseConfig {
    const NAME: &'static str = "course";
    const DEFAULT_PATH: &'static str = "configs/course.toml";
    const EMBEDDED: &'static str = include_str!("../../configs/course.toml");

    fn validate(&self) -> Result<(), (String, String)> {
        in_range("laps", f64::from(self.laps), 1.0, 100.0, "laps")?;
        if self.tires_along_m.len() < 2 {
            return Err((
                "tires_along_m".into(),
                format!("a zigzag needs two tires or more, got {:?}", self.tires_along_m),
            ));
        }
        if self.tires_along_m.windows(2).any(|w| w[1] <= w[0]) || self.tires_along_m.iter().any(|x| !x.is_finite()) {
            return Err((
                "tires_along_m".into(),
                format!("expected increasing positions, got {:?}", self.tires_along_m),
            ));
        }
        let last = self.tires_along_m[self.tires_along_m.len() - 1];
        if !(self.box_m[0] > last + self.tire_outer_radius_m + 0.5 * self.box_size_m[0]) || self.box_m[1].abs() > 1e3 {
            return Err((
                "box_m".into(),
                format!("the box must come after the last tire (x > {last} m), got {:?}", self.box_m),
            ));
        }
        for (k, v) in [
            ("tire_outer_radius_m", self.tire_outer_radius_m),
            ("tire_width_m", self.tire_width_m),
            ("tire_height_m", self.tire_height_m),
            ("box_size_m[0]", self.box_size_m[0]),
            ("box_size_m[1]", self.box_size_m[1]),
            ("box_size_m[2]", self.box_size_m[2]),
        ] {
            in_range(k, f64::from(v), 1e-3, 5.0, "m")?;
        }
        if self.tire_width_m >= self.tire_outer_radius_m {
            return Err(("tire_width_m".into(), "must be under tire_outer_radius_m".into()));
        }
        in_range("box_yaw_rad", f64::from(self.box_yaw_rad), -7.0, 7.0, "rad")?;
        in_range("walk_mps", f64::from(self.walk_mps), 0.1, 5.0, "m/s")?;
        in_range("arrived_m", f64::from(self.arrived_m), 0.05, 5.0, "m")?;
        in_range("stop_hold_s", f64::from(self.stop_hold_s), 0.0, 60.0, "s")?;
        in_range("start_wait_s", f64::from(self.start_wait_s), 0.0, 60.0, "s")?;
        in_range("timeout_s", f64::from(self.timeout_s), 1.0, 600.0, "s")?;
        for (k, p) in [("zigzag_station_m", self.zigzag_station_m), ("jump_station_m", self.jump_station_m)]
            .into_iter()
            .chain(self.return_via_m.iter().map(|p| ("return_via_m", *p)))
        {
            if p.iter().any(|v| !v.is_finite() || v.abs() > 1e3) {
                return Err((k.into(), format!("expected a position within 1 km, got {p:?}")));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_file_is_the_default_and_bad_layouts_are_named() {
        let file: CourseConfig = toml::from_str(CourseConfig::EMBEDDED).unwrap();
        assert_eq!(file, CourseConfig::default());
        assert!(file.validate().is_ok());
        let bad = CourseConfig { tires_along_m: vec![2.0, 1.0], ..CourseConfig::default() };
        assert_eq!(bad.validate().unwrap_err().0, "tires_along_m");
        let bad = CourseConfig { box_m: [6.0, 0.0], ..CourseConfig::default() };
        assert_eq!(bad.validate().unwrap_err().0, "box_m");
        let bad = CourseConfig { laps: 0, ..CourseConfig::default() };
        assert_eq!(bad.validate().unwrap_err().0, "laps");
    }
}
