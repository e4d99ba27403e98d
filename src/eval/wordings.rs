//! The verbal commands of the evaluation sessions, as a person or a recogniser might put them: every
//! command reworded from a list of wordings (one drawn per command per episode, as training draws its
//! paraphrases), then grounded as `lure deploy` grounds what it hears (`interaction::grounding`): each input
//! becomes the command it is understood as, and one not understood is dropped, so the command before it
//! stays in force.

use crate::config::GroundingConfig;
use crate::interaction::encoder::TextEncoder;
use crate::interaction::grounding::Grounding;
use crate::interaction::paraphrase::Paraphrases;
use crate::rng::Rng;
use crate::scene::Scene;
use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;

/// Rewrites every command that `wordings` lists with one of its wordings, drawn once per command and episode
/// from `seed` (the same draws for the same sessions and seed). Returns how many commands were rewritten.
pub fn reword(scenes: &mut [(PathBuf, Scene)], wordings: &Paraphrases, seed: u64) -> usize {
    let mut n = 0;
    for (s, (_, scene)) in scenes.iter_mut().enumerate() {
        for e in &mut scene.episodes {
            let mut rng = Rng::fork(seed ^ 0x5eed_0057_0ad5, ((s as u64) << 20) | e.index as u64);
            let mut drawn: HashMap<String, String> = HashMap::new();
            for (_, text) in &mut e.commands {
                if wordings.of(text) == [text.as_str()] {
                    continue;
                }
                let w = drawn.entry(text.clone()).or_insert_with(|| wordings.draw(text, &mut rng).to_string());
                *text = w.clone();
                n += 1;
            }
        }
    }
    n
}

/// What grounding made of the sessions' commands.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GroundingTally {
    /// Verbal inputs grounded.
    pub inputs: usize,
    /// Understood as the command that was meant (before any rewording).
    pub right: usize,
    /// Understood as another command.
    pub wrong: usize,
    /// Not understood (dropped).
    pub not_understood: usize,
    /// What each distinct input text was understood as ("" for not understood).
    pub understood_as: BTreeMap<String, String>,
}

/// Replaces every command with the command it is understood as, dropping those not understood. `meant`
/// holds each episode's commands before rewording ([`commands_of`]), to tell right from wrong.
pub fn ground(
    scenes: &mut [(PathBuf, Scene)],
    meant: &[Vec<Vec<String>>],
    enc: &dyn TextEncoder,
    grounding: &Grounding,
    paraphrases: &Paraphrases,
    rules: &GroundingConfig,
) -> anyhow::Result<GroundingTally> {
    let mut tally = GroundingTally::default();
    let mut cache: HashMap<String, Option<String>> = HashMap::new();
    for (s, (_, scene)) in scenes.iter_mut().enumerate() {
        for (k, e) in scene.episodes.iter_mut().enumerate() {
            let mut kept = Vec::with_capacity(e.commands.len());
            for ((t, text), was) in e.commands.drain(..).zip(&meant[s][k]) {
                let u = match cache.get(&text) {
                    Some(u) => u.clone(),
                    None => {
                        let u = grounding.understand(enc, &text, rules)?.command;
                        tally.understood_as.insert(text.clone(), u.clone().unwrap_or_default());
                        cache.insert(text.clone(), u.clone());
                        u
                    }
                };
                tally.inputs += 1;
                let meant_command = paraphrases.command_of(was);
                match u {
                    Some(c) => {
                        if Some(c.as_str()) == meant_command {
                            tally.right += 1;
                        } else {
                            tally.wrong += 1;
                        }
                        kept.push((t, c));
                    }
                    None => tally.not_understood += 1,
                }
            }
            e.commands = kept;
        }
    }
    Ok(tally)
}

/// Each episode's commands, per scene: what `ground` compares with.
pub fn commands_of(scenes: &[(PathBuf, Scene)]) -> Vec<Vec<Vec<String>>> {
    scenes
        .iter()
        .map(|(_, s)| s.episodes.iter().map(|e| e.commands.iter().map(|(_, t)| t.clone()).collect()).collect())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{Pose, Vec3};
    use crate::scene::Episode;

    /// The embedded copy of `data/wordings-heldout.toml`.
    const HELD_OUT: &str = include_str!("../../data/wordings-heldout.toml");

    fn normal(t: &str) -> String {
        t.chars().filter(|c| c.is_alphanumeric() || *c == ' ').collect::<String>().to_lowercase()
    }

    #[test]
    fn the_held_out_wordings_are_in_no_list_training_or_grounding_uses() {
        let p = Paraphrases::load(None).unwrap();
        let h = Paraphrases::parse(HELD_OUT, "data/wordings-heldout.toml").unwrap();
        let known: std::collections::HashSet<String> = p
            .commands()
            .iter()
            .flat_map(|c| p.of(c))
            .chain(p.commands().iter().map(String::as_str))
            .map(normal)
            .collect();
        let mut n = 0;
        for c in h.commands() {
            assert!(p.commands().contains(c), "{c} is not a command");
            for w in h.of(c) {
                assert!(!known.contains(&normal(w)), "\"{w}\" is in paraphrases.toml");
                n += 1;
            }
        }
        assert!(n >= 6 * 12, "{n} wordings");
    }

    fn scene(commands: &[&str]) -> (PathBuf, Scene) {
        let e = |index| Episode {
            index,
            scenario: crate::scenario::Scenario::GoThere,
            start_ns: 0,
            end_ns: 1,
            start_pose: Pose::IDENTITY,
            start_joints_rad: None,
            commands: commands.iter().enumerate().map(|(k, c)| (k as u64, c.to_string())).collect(),
            gestures: Vec::new(),
            goals: vec![(0, Vec3::ZERO)],
            trajectory: Vec::new(),
            states: Vec::new(),
        };
        let s = Scene {
            subject: "1".into(),
            terrain: Default::default(),
            obstacles: Vec::new(),
            episodes: (0..20).map(e).collect(),
        };
        ("s.mcap".into(), s)
    }

    #[test]
    fn rewording_draws_one_wording_per_command_and_episode_and_grounding_maps_them_back() {
        let w = Paraphrases::parse(
            "[[command]]\ncommand = \"go there\"\ntexts = [\"go they're\", \"head on over there\", \"blue cheese\"]\n",
            "test",
        )
        .unwrap();
        let mut scenes = vec![scene(&["go there", "stop", "go there"])];
        let meant = commands_of(&scenes);
        assert_eq!(reword(&mut scenes, &w, 7), 40);
        let again = {
            let mut s = vec![scene(&["go there", "stop", "go there"])];
            reword(&mut s, &w, 7);
            commands_of(&s)
        };
        assert_eq!(commands_of(&scenes), again, "the same draws for the same seed");
        let drawn: std::collections::BTreeSet<String> =
            scenes[0].1.episodes.iter().map(|e| e.commands[0].1.clone()).collect();
        assert_eq!(drawn.len(), 3, "{drawn:?}");
        for e in &scenes[0].1.episodes {
            assert_eq!(e.commands[0].1, e.commands[2].1, "one wording per command and episode");
            assert_eq!(e.commands[1].1, "stop", "stop is not in the list: left alone");
        }
        let enc = crate::interaction::text::MiniLm::new().unwrap();
        let p = Paraphrases::load(None).unwrap();
        let g = Grounding::new(&enc, &p).unwrap();
        let t = ground(&mut scenes, &meant, &enc, &g, &p, &GroundingConfig::default()).unwrap();
        assert_eq!(t.inputs, 60);
        assert_eq!(t.understood_as["go they're"], "go there");
        assert_eq!(t.understood_as["blue cheese"], "", "nonsense is not understood");
        for e in &scenes[0].1.episodes {
            let kept: Vec<&str> = e.commands.iter().map(|(_, c)| c.as_str()).collect();
            assert!(kept == ["go there", "stop", "go there"] || kept == ["stop"], "{kept:?}");
        }
        assert_eq!(t.right + t.not_understood, 60);
        assert!(t.not_understood > 0 && t.right > 20, "{t:?}");
    }
}
