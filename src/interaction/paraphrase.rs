//! Paraphrase augmentation of verbal commands (paper IV-E): `data/paraphrases.toml` holds N_v = 20
//! wordings per command; training draws one per command per episode.

use crate::rng::Rng;
use anyhow::Context;
use serde::Deserialize;
use std::collections::HashMap;
use std::path::Path;

/// The embedded copy of `data/paraphrases.toml`.
pub const EMBEDDED: &str = include_str!("../../data/paraphrases.toml");

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Entry {
    command: String,
    #[serde(default)]
    aliases: Vec<String>,
    texts: Vec<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    command: Vec<Entry>,
}

/// Paraphrase lists by (lower-cased) command text, aliases included.
#[derive(Debug, Clone, Default)]
pub struct Paraphrases {
    lists: HashMap<String, Vec<String>>,
    /// The command each command text and alias (lower-cased) stands for.
    owner: HashMap<String, String>,
    /// The commands, in file order.
    commands: Vec<String>,
}

fn key(text: &str) -> String {
    text.trim().to_lowercase()
}

impl Paraphrases {
    pub fn parse(text: &str, origin: &str) -> anyhow::Result<Self> {
        let f: File = toml::from_str(text).with_context(|| format!("paraphrases {origin}"))?;
        let mut lists = HashMap::new();
        let mut owner = HashMap::new();
        let mut commands = Vec::new();
        for e in f.command {
            commands.push(e.command.clone());
            anyhow::ensure!(!e.texts.is_empty(), "paraphrases {origin}: command `{}` has no texts", e.command);
            for k in std::iter::once(&e.command).chain(&e.aliases) {
                lists.insert(key(k), e.texts.clone());
                owner.insert(key(k), e.command.clone());
            }
        }
        Ok(Self { lists, owner, commands })
    }

    /// `path`, else the embedded copy.
    pub fn load(path: Option<&Path>) -> anyhow::Result<Self> {
        match path {
            Some(p) => {
                let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
                Self::parse(&text, &p.display().to_string())
            }
            None => Self::parse(EMBEDDED, "data/paraphrases.toml (embedded)"),
        }
    }

    /// The commands (not their aliases), in file order.
    pub fn commands(&self) -> &[String] {
        &self.commands
    }

    /// All wordings of `text` (itself when it has none).
    pub fn of<'a>(&'a self, text: &'a str) -> Vec<&'a str> {
        match self.lists.get(&key(text)) {
            Some(l) => l.iter().map(String::as_str).collect(),
            None => vec![text],
        }
    }

    /// The command `text` is, or is an alias of.
    pub fn command_of(&self, text: &str) -> Option<&str> {
        self.owner.get(&key(text)).map(String::as_str)
    }

    /// One wording of `text`, drawn.
    pub fn draw<'a>(&'a self, text: &'a str, rng: &mut Rng) -> &'a str {
        let all = self.of(text);
        all[(rng.next_u64() % all.len() as u64) as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_command_has_twenty_distinct_paraphrases_and_aliases_share_them() {
        let p = Paraphrases::load(None).unwrap();
        for c in ["stop", "go there", "come here", "follow me", "come around", "jump over", "zigzag"] {
            let l = p.of(c);
            let mut d = l.clone();
            d.sort_unstable();
            d.dedup();
            assert_eq!((l.len(), d.len()), (20, 20), "{c}");
            assert_eq!(l[0], c, "the command itself comes first");
        }
        assert_eq!(p.of("Jump over it"), p.of("jump over"));
        assert_eq!(p.command_of("Go over there"), Some("go there"));
        assert_eq!(p.command_of("over there"), None, "a paraphrase is not an alias");
        assert_eq!(p.of("do a backflip"), vec!["do a backflip"]);
        let mut rng = Rng::seed(1);
        let drawn: std::collections::BTreeSet<&str> = (0..200).map(|_| p.draw("zigzag", &mut rng)).collect();
        assert!(drawn.len() > 15);
    }
}
