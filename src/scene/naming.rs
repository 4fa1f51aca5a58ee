//! Feature names, as in the paper (§3 there): faces `F<n>`, edges `E<i><j>`
//! after their two faces (smaller number first), vertices `V<i><j><k>` after
//! the faces meeting there (sorted).
//!
//! Rules:
//! - A scene file may name a face by a point on it (`F1 = [x, y, z]`).
//!   Every other face gets the smallest free number, taking faces in the
//!   order of the smallest (solid index, local polygon index) contributing to
//!   them. Local indices are fixed in each solid's own frame, so neither the
//!   world transform nor a rigid motion of the scene changes any name.
//! - Where any of the numbers has two or more digits, the numbers are
//!   separated by `_` (E4_12, V1_4_12); otherwise they are written together
//!   (E14, V148).
//! - Two faces can meet along more than one edge. The longest such edge gets
//!   the plain name, the others the suffixes b, c, ... by decreasing length
//!   (equal lengths: by midpoint in scene coordinates, x then y then z).
//!   Vertices sharing a face set are suffixed likewise, ordered by position
//!   in scene coordinates.

use nalgebra::{Isometry3, Point3};

/// Joins feature numbers per the rule above: `E` + [1, 4] gives E14,
/// `E` + [4, 12] gives E4_12.
pub fn compose(prefix: char, numbers: &[usize]) -> String {
    let parts: Vec<String> = numbers.iter().map(|n| n.to_string()).collect();
    let sep = if numbers.iter().any(|&n| n >= 10) { "_" } else { "" };
    format!("{prefix}{}", parts.join(sep))
}

/// Suffix for the k-th (0-based) of several features with one base name.
pub fn suffix(k: usize) -> String {
    if k == 0 {
        String::new()
    } else if k < 26 {
        ((b'a' + k as u8) as char).to_string()
    } else {
        format!("_{k}")
    }
}

/// The face number of a name `F<n>` (n >= 1, no leading zero).
pub fn face_number(name: &str) -> Option<usize> {
    let digits = name.strip_prefix('F')?;
    if digits.is_empty() || digits.starts_with('0') || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// A position key in scene coordinates (undoing the world transform),
/// rounded to `grid` (m), for ordering that a rigid motion does not change.
pub fn scene_key(world: &Isometry3<f64>, p: &Point3<f64>, grid: f64) -> [i64; 3] {
    let q = world.inverse_transform_point(p);
    [(q.x / grid).round() as i64, (q.y / grid).round() as i64, (q.z / grid).round() as i64]
}

/// Assigns base name + suffix within groups of equal base names; `order`
/// gives the sort key of each item within its group.
pub fn assign_with_suffixes<K: Ord>(bases: &[String], order: impl Fn(usize) -> K) -> Vec<String> {
    let mut idx: Vec<usize> = (0..bases.len()).collect();
    idx.sort_by(|&a, &b| bases[a].cmp(&bases[b]).then_with(|| order(a).cmp(&order(b))));
    let mut names = vec![String::new(); bases.len()];
    let mut k = 0;
    for (pos, &i) in idx.iter().enumerate() {
        if pos > 0 && bases[idx[pos - 1]] == bases[i] {
            k += 1;
        } else {
            k = 0;
        }
        names[i] = format!("{}{}", bases[i], suffix(k));
    }
    names
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn composes_names_as_the_paper_writes_them() {
        assert_eq!(compose('E', &[1, 4]), "E14");
        assert_eq!(compose('V', &[1, 4, 8]), "V148");
        assert_eq!(compose('E', &[4, 12]), "E4_12");
        assert_eq!(compose('V', &[1, 4, 12]), "V1_4_12");
        assert_eq!(face_number("F12"), Some(12));
        assert_eq!(face_number("F0"), None);
        assert_eq!(face_number("F01"), None);
        assert_eq!(face_number("floor"), None);
    }

    #[test]
    fn suffixes_follow_the_order() {
        let bases = vec!["E14".to_string(), "E12".to_string(), "E14".to_string(), "E14".to_string()];
        let len = [0.025, 0.05, 0.155, 0.1];
        // longer first
        let names = assign_with_suffixes(&bases, |i| std::cmp::Reverse((len[i] * 1e6) as i64));
        assert_eq!(names, vec!["E14c", "E12", "E14", "E14b"]);
    }
}
