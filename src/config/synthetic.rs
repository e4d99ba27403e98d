//! The synthetic luring session's config (`lure collect --synthetic`): the rod handler.

use super::ConfigFile;
use serde::{Deserialize, Serialize};

/// How the simulated rod handler leads the robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SyntheticConfig {
    /// Height the rod's tip is held at, m. Default 0.35.
    pub rod_tip_height_m: f32,
    /// The robot has arrived when this close to the path's end, m. Default 0.3.
    pub arrived_m: f32,
    /// The person gives up waiting for the robot after this long, s. Default 30.
    pub lead_timeout_s: f32,
    /// Follow me: the rod's tip is held this far beside the walking person, on the raised hand's side, m.
    /// Default 0.7.
    pub follow_beside_m: f32,
    /// ... and this far behind them, m. Default 0.2.
    pub follow_behind_m: f32,
    /// Jump over: the box's height is drawn uniformly from this range, m (lowest, highest). Default
    /// [0.15, 0.25]: knee height for a Go2-class robot, what a person luring a dog over a box would use.
    pub jump_over_box_height_m: [f32; 2],
    /// How far ahead of the robot the rod's tip is held along the path, per scenario (follow me's rod follows
    /// the person instead), m.
    pub rod_lead_m: RodLead,
}

/// The rod's lead per scenario, m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default, rename_all = "kebab-case")]
pub struct RodLead {
    pub stop: f32,
    pub go_there: f32,
    pub come_here: f32,
    pub come_around: f32,
    pub jump_over: f32,
    pub zigzag: f32,
}

impl RodLead {
    /// Every scenario's lead, named as the scenario.
    pub fn entries(&self) -> [(&'static str, f32); 6] {
        [
            ("stop", self.stop),
            ("go-there", self.go_there),
            ("come-here", self.come_here),
            ("come-around", self.come_around),
            ("jump-over", self.jump_over),
            ("zigzag", self.zigzag),
        ]
    }
}

impl Default for RodLead {
    fn default() -> Self {
        Self { stop: 0.7, go_there: 0.7, come_here: 0.7, come_around: 0.6, jump_over: 1.05, zigzag: 0.5 }
    }
}

impl Default for SyntheticConfig {
    fn default() -> Self {
        Self {
            rod_tip_height_m: 0.35,
            arrived_m: 0.3,
            lead_timeout_s: 30.0,
            follow_beside_m: 0.7,
            follow_behind_m: 0.2,
            jump_over_box_height_m: [0.15, 0.25],
            rod_lead_m: RodLead::default(),
        }
    }
}

impl ConfigFile for SyntheticConfig {
    const NAME: &'static str = "synthetic";
    const DEFAULT_PATH: &'static str = "configs/synthetic.toml";
    const EMBEDDED: &'static str = include_str!("../../configs/synthetic.toml");

    fn validate(&self) -> Result<(), (String, String)> {
        let leads = self.rod_lead_m.entries().map(|(s, v)| (format!("rod_lead_m.{s}"), v));
        let named = [
            ("rod_tip_height_m".to_string(), self.rod_tip_height_m),
            ("arrived_m".to_string(), self.arrived_m),
            ("lead_timeout_s".to_string(), self.lead_timeout_s),
            ("follow_beside_m".to_string(), self.follow_beside_m),
        ];
        for (k, v) in named.into_iter().chain(leads) {
            if !(v > 0.0 && v.is_finite()) {
                return Err((k, format!("expected a positive number, got {v}")));
            }
        }
        if !(self.follow_behind_m >= 0.0 && self.follow_behind_m.is_finite()) {
            let v = self.follow_behind_m;
            return Err(("follow_behind_m".into(), format!("expected a non-negative number, got {v}")));
        }
        let [lo, hi] = self.jump_over_box_height_m;
        if !(lo > 0.0 && lo <= hi && hi.is_finite()) {
            return Err((
                "jump_over_box_height_m".into(),
                format!("expected [lowest, highest] with 0 < lowest <= highest, got [{lo}, {hi}]"),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::parse_str;

    #[test]
    fn the_default_file_is_the_default() {
        let c: SyntheticConfig = parse_str(SyntheticConfig::EMBEDDED, "synthetic.toml", &[]).unwrap();
        assert_eq!(c, SyntheticConfig::default());
    }

    #[test]
    fn a_bad_lead_names_its_scenario() {
        let sets = ["rod_lead_m.jump-over=0".to_string()];
        let e = parse_str::<SyntheticConfig>(SyntheticConfig::EMBEDDED, "s.toml", &sets).unwrap_err().to_string();
        assert!(e.contains("s.toml") && e.contains("rod_lead_m.jump-over"), "{e}");
        let e = parse_str::<SyntheticConfig>("[rod_lead_m]\njump_over = 1.0\n", "s.toml", &[]).unwrap_err();
        assert!(e.to_string().contains("jump_over"), "{e}");
        let sets = ["jump_over_box_height_m=[0.25, 0.15]".to_string()];
        let e = parse_str::<SyntheticConfig>(SyntheticConfig::EMBEDDED, "s.toml", &sets).unwrap_err().to_string();
        assert!(e.contains("s.toml") && e.contains("jump_over_box_height_m"), "{e}");
    }
}
