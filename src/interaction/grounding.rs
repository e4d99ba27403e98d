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
        let v = unit(enc.embed_batch(&[text])?.remove(0));
        let (k, s) = self
            .anchors
            .iter()
            .map(|(k, a)| (*k, a.iter().zip(&v).map(|(x, y)| x * y).sum::<f32>()))
            .fold((0, f32::NEG_INFINITY), |b, x| if x.1 > b.1 { x } else { b });
        let nearest = self.commands.get(k).cloned().unwrap_or_default();
        Ok(Understood { command: (s >= floor).then(|| nearest.clone()), nearest, similarity: s })
    }
}
