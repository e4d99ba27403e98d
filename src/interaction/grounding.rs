//! Which command an utterance means, by two kinds of evidence against every paraphrase of every command:
//! its meaning (the nearest paraphrase in the text encoder's embedding space, by cosine similarity), which
//! carries free wordings ("follow me please buddy"), and its sound (the nearest paraphrase by phonetic key,
//! `interaction::phonetic`), which carries a recogniser's slips ("comb here", "sig sag") that mean nothing
//! near the command. The sound decides when it is at least `phonetic_floor` similar and at least as similar
//! as the meaning; else the meaning, at least `floor` similar; else the utterance is not understood.

use super::encoder::{TextEncoder, TextError};
use super::paraphrase::Paraphrases;
use super::phonetic;
use crate::config::GroundingConfig;

/// Every command's paraphrases, embedded and keyed once.
pub struct Grounding {
    commands: Vec<String>,
    /// (command index, unit embedding, phonetic key) per paraphrase.
    anchors: Vec<(usize, Vec<f32>, String)>,
}

/// What an utterance was understood as.
#[derive(Debug, Clone, PartialEq)]
pub struct Understood {
    /// The command, or `None` when nothing is near enough.
    pub command: Option<String>,
    /// The nearest command whatever the floors, and its similarity (cosine, or phonetic where the sound
    /// decided).
    pub nearest: String,
    pub similarity: f32,
    /// Whether the sound decided (else the meaning).
    pub by_sound: bool,
}

fn unit(mut v: Vec<f32>) -> Vec<f32> {
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-12);
    v.iter_mut().for_each(|x| *x /= n);
    v
}

impl Grounding {
    pub fn new(enc: &dyn TextEncoder, p: &Paraphrases) -> Result<Self, TextError> {
        let commands = p.commands().to_vec();
        let mut anchors = Vec::new();
        for (k, c) in commands.iter().enumerate() {
            let texts = p.of(c);
            let embedded = enc.embed_batch(&texts)?.into_iter().zip(&texts);
            anchors.extend(embedded.map(|(v, t)| (k, unit(v), phonetic::key(t))));
        }
        Ok(Self { commands, anchors })
    }

    /// The command `text` means, if any.
    pub fn understand(
        &self,
        enc: &dyn TextEncoder,
        text: &str,
        rules: &GroundingConfig,
    ) -> Result<Understood, TextError> {
        Ok(self.understand_embedded(text, &enc.embed_batch(&[text])?.remove(0), rules))
    }

    /// The same with the utterance's embedding given (by the encoder this was built with).
    pub fn understand_embedded(&self, text: &str, embedding: &[f32], rules: &GroundingConfig) -> Understood {
        let best = |score: &dyn Fn(&(usize, Vec<f32>, String)) -> f32| {
            self.anchors
                .iter()
                .map(|a| (a.0, score(a)))
                .fold((0, f32::NEG_INFINITY), |b, x| if x.1 > b.1 { x } else { b })
        };
        let v = unit(embedding.to_vec());
        let cos = |a: &[f32]| a.iter().zip(&v).map(|(x, y)| x * y).sum::<f32>();
        let meaning = best(&|(_, a, _)| cos(a));
        let sounds = phonetic::key(text);
        // Equal sounds are told apart by meaning.
        let sound = best(&|(_, a, k)| phonetic::similarity(&sounds, k) + 1e-3 * cos(a));
        let by_sound = sound.1 >= rules.phonetic_floor && sound.1 >= meaning.1;
        let ((k, s), floor) = if by_sound { (sound, rules.phonetic_floor) } else { (meaning, rules.floor) };
        let nearest = self.commands.get(k).cloned().unwrap_or_default();
        Understood { command: (s >= floor).then(|| nearest.clone()), nearest, similarity: s, by_sound }
    }
}

/// How a list of wordings grounds: the share understood as their own command, and the others.
#[derive(Debug, Clone, serde::Serialize)]
pub struct GroundedShare {
    pub wordings: usize,
    pub right: f32,
    pub misses: Vec<Miss>,
}

/// A wording not understood as the command it was written for.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Miss {
    pub said: String,
    pub meant: String,
    /// What it was understood as (`None`: not understood).
    pub understood: Option<String>,
    pub similarity: f32,
}

/// Grounds every wording of every command of `wordings` at `floor`.
pub fn grounded_share(
    g: &Grounding,
    enc: &dyn TextEncoder,
    wordings: &Paraphrases,
    rules: &GroundingConfig,
) -> Result<GroundedShare, TextError> {
    let (mut n, mut right, mut misses) = (0, 0, Vec::new());
    for c in wordings.commands() {
        let said = wordings.of(c);
        for (text, e) in said.iter().zip(enc.embed_batch(&said)?) {
            let u = g.understand_embedded(text, &e, rules);
            n += 1;
            if u.command.as_deref() == Some(c.as_str()) {
                right += 1;
            } else {
                let m =
                    Miss { said: text.to_string(), meant: c.clone(), understood: u.command, similarity: u.similarity };
                misses.push(m);
            }
        }
    }
    Ok(GroundedShare { wordings: n, right: right as f32 / n.max(1) as f32, misses })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slips_and_free_wordings_find_their_command_and_nonsense_none() {
        let enc = crate::interaction::text::MiniLm::new().unwrap();
        let g = Grounding::new(&enc, &Paraphrases::load(None).unwrap()).unwrap();
        for (said, meant) in [
            ("come hear", "come here"),
            ("Come here.", "come here"),
            ("go they're", "go there"),
            ("jump over the marks", "jump over"),
            ("follow me please buddy", "follow me"),
            ("comb here", "come here"),
            ("sig sag", "zigzag"),
        ] {
            let u = g.understand(&enc, said, &GroundingConfig::default()).unwrap();
            assert_eq!(u.command.as_deref(), Some(meant), "{said}: {u:?}");
        }
        let u = g.understand(&enc, "the weather is nice today", &GroundingConfig::default()).unwrap();
        assert_eq!(u.command, None, "{u:?}");
    }
}
