//! How an utterance sounds, roughly: a phonetic key in the manner of Metaphone, and a similarity between two
//! keys. A recogniser's slips are homophones of what was said ("come hear", "comb here", "go they're", "sig
//! sag"), which a text encoder places by meaning, often far from the command; their keys are the command's.
//!
//! The key spells consonant sounds, with voiced and voiceless pairs merged (b/p, d/t, g/k, v/f, z/s, j/ch/sh)
//! and the nasals (m/n), because those are what a recogniser confuses; vowels count only at the start of a
//! word. The words' keys are
//! joined without spaces, so split and merged words ("zig zag", "zigzag", "jumper over") key alike.

/// The phonetic key of `text`.
pub fn key(text: &str) -> String {
    let mut out = String::new();
    for word in text.split(|c: char| c.is_whitespace() || c == '-' || c == ',' || c == '.' || c == '!' || c == '?') {
        let w: Vec<char> = word.chars().filter(|c| c.is_ascii_alphabetic()).map(|c| c.to_ascii_lowercase()).collect();
        word_key(&w, &mut out);
    }
    out
}

fn is_vowel(c: Option<&char>) -> bool {
    matches!(c, Some('a' | 'e' | 'i' | 'o' | 'u'))
}

fn word_key(w: &[char], out: &mut String) {
    let at = |i: usize| w.get(i);
    let mut i = 0;
    // Silent first letters.
    if let (Some(a), Some(b)) = (at(0), at(1))
        && matches!((a, b), ('k' | 'g' | 'p', 'n') | ('w', 'r'))
    {
        i = 1;
    }
    let start = out.len();
    let push = |s: &str, out: &mut String| {
        // Doubled sounds collapse within a word.
        if !s.is_empty() && !(out.len() > start && out.ends_with(s)) {
            out.push_str(s);
        }
    };
    if is_vowel(at(i)) {
        push("A", out);
        i += 1;
    }
    while i < w.len() {
        let c = w[i];
        let next = at(i + 1);
        let soft = matches!(next, Some('e' | 'i' | 'y'));
        let (sound, skip): (&str, usize) = match c {
            'a' | 'e' | 'i' | 'o' | 'u' => ("", 1),
            'b' if i > 0 && w[i - 1] == 'm' && i + 1 == w.len() => ("", 1), // comb, climb
            'b' | 'p' if next == Some(&'h') && c == 'p' => ("F", 2),
            'b' | 'p' => ("P", 1),
            'c' if next == Some(&'h') => ("X", 2),
            'c' if next == Some(&'k') => ("K", 2),
            'c' if soft => ("S", 1),
            'c' | 'k' | 'q' => ("K", 1),
            'd' | 't' if next == Some(&'h') => ("0", 2),
            't' if next == Some(&'c') && at(i + 2) == Some(&'h') => ("X", 3),
            'd' | 't' => ("T", 1),
            'g' if next == Some(&'h') => ("", 2), // through, night
            'g' if soft => ("X", 1),
            'g' => ("K", 1),
            'j' => ("X", 1),
            's' if next == Some(&'h') => ("X", 2),
            's' | 'z' => ("S", 1),
            'x' => ("KS", 1),
            'f' | 'v' => ("F", 1),
            'h' if is_vowel(next) => ("H", 1),
            'w' | 'y' if is_vowel(next) => (if c == 'w' { "W" } else { "Y" }, 1),
            'h' | 'w' | 'y' => ("", 1),
            'l' => ("L", 1),
            'm' | 'n' => ("N", 1),
            'r' => ("R", 1),
            _ => ("", 1),
        };
        push(sound, out);
        i += skip;
    }
}

/// 1 - the edit distance between two keys over the longer one's length: 1 for the same sounds, 0 for nothing
/// in common (and for two empty keys, which carry no evidence).
pub fn similarity(a: &str, b: &str) -> f32 {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let n = a.len().max(b.len());
    if n == 0 {
        return 0.0;
    }
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let up = row[j + 1];
            row[j + 1] = (diag + usize::from(ca != cb)).min(up + 1).min(row[j] + 1);
            diag = up;
        }
    }
    1.0 - row[b.len()] as f32 / n as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn homophones_split_and_merged_words_key_alike() {
        for (a, b) in [
            ("come here", "come hear"),
            ("come here", "comb here"),
            ("go there", "go they're"),
            ("go there", "go their"),
            ("zig zag", "zigzag"),
            ("zig zag", "sig sag"),
            ("jump over", "champ over"),
            ("jump over the box", "jump over the bocks"),
            ("weave through", "weave threw"),
            ("follow me", "fallow me"),
            ("knee", "nee"),
            ("follow me", "follow knee"),
        ] {
            assert_eq!(key(a), key(b), "{a} / {b}");
        }
        assert_eq!(key("come here"), "KNHR");
        assert_eq!(key("over"), "AFR");
    }

    #[test]
    fn similarity_is_one_minus_the_normalised_edit_distance() {
        assert_eq!(similarity("KMHR", "KMHR"), 1.0);
        assert_eq!(similarity("K0R", "K0AR"), 0.75);
        assert_eq!(similarity("", ""), 0.0);
        assert_eq!(similarity("ABC", ""), 0.0);
        assert!(similarity(&key("the weather is nice today"), &key("come here")) < 0.3);
    }
}
