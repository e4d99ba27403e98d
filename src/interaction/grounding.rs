//! Which command an utterance means: the nearest of the commands' paraphrases in the text encoder's
//! embedding space (cosine similarity), with that similarity as a confidence, and "not understood" below a
//! floor. A recogniser's slips ("come hear") and free wordings land near the command they mean, where a
//! string match would miss them.

use super::encoder::{TextEncoder, TextError};
use super::paraphrase::Paraphrases;

/// Every command's paraphrases, embedded once.
pub struct Grounding {
    commands: Vec<String>,
    /// (command index, unit embedding) per paraphrase.
    anchors: Vec<(usize, Vec<f32>)>,
}

/// What an utterance was understood as.
#[derive(Debug, Clone, PartialEq)]
pub struct Understood {
    /// The command, or `None` when nothing is near enough.
    pub command: Option<String>,
    /// The nearest command whatever the floor, and its cosine similarity.
    pub nearest: String,
    pub similarity: f32,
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
            anchors.extend(enc.embed_batch(&texts)?.into_iter().map(|v| (k, unit(v))));
        }
        Ok(Self { commands, anchors })
    }

    /// The command `text` means, if any paraphrase is at least `floor` similar.
    pub fn understand(&self, enc: &dyn TextEncoder, text: &str, floor: f32) -> Result<Understood, TextError> {
        Ok(self.understand_embedding(&enc.embed_batch(&[text])?.remove(0), floor))
    }

    /// The same from the utterance's embedding (by the encoder this was built with).
    pub fn understand_embedding(&self, embedding: &[f32], floor: f32) -> Understood {
        let v = unit(embedding.to_vec());
        let (k, s) = self
            .anchors
            .iter()
            .map(|(k, a)| (*k, a.iter().zip(&v).map(|(x, y)| x * y).sum::<f32>()))
            .fold((0, f32::NEG_INFINITY), |b, x| if x.1 > b.1 { x } else { b });
        let nearest = self.commands.get(k).cloned().unwrap_or_default();
        Understood { command: (s >= floor).then(|| nearest.clone()), nearest, similarity: s }
    }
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
        ] {
            let u = g.understand(&enc, said, 0.5).unwrap();
            assert_eq!(u.command.as_deref(), Some(meant), "{said}: {u:?}");
        }
        let u = g.understand(&enc, "the weather is nice today", 0.5).unwrap();
        assert_eq!(u.command, None, "{u:?}");
    }
}
