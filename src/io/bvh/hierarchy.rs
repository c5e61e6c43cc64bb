//! The `HIERARCHY` section: joints, offsets and channels, in file units.
//!
//! Parsed with an explicit stack (no recursion), so a deeply nested or
//! hostile file cannot overflow the call stack.

use glam::DVec3;

use super::lex::{at, excerpt, number, Tok};
use crate::error::{Error, Result};

/// Most joints (End Sites included) a file may declare.
pub const MAX_JOINTS: usize = 10_000;

/// One channel of a joint: which quantity and which axis (0 = X, 1 = Y, 2 = Z).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Channel {
    /// `Xposition` / `Yposition` / `Zposition`, file units.
    Position(usize),
    /// `Xrotation` / `Yrotation` / `Zrotation`, degrees.
    Rotation(usize),
}

impl Channel {
    /// Parses a channel name, case-insensitively.
    pub(super) fn from_name(s: &str) -> Option<Self> {
        let l = s.to_ascii_lowercase();
        let axis = match l.as_bytes().first()? {
            b'x' => 0,
            b'y' => 1,
            b'z' => 2,
            _ => return None,
        };
        match &l[1..] {
            "position" => Some(Channel::Position(axis)),
            "rotation" => Some(Channel::Rotation(axis)),
            _ => None,
        }
    }
}

/// A joint as declared in the file.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct RawJoint {
    /// Name from the file; End Sites get `<parent>_end`.
    pub name: String,
    /// Parent joint (index into the joint list, always smaller).
    pub parent: Option<usize>,
    /// OFFSET, file units.
    pub offset: DVec3,
    /// Channels in file order.
    pub channels: Vec<Channel>,
    /// Whether this is an `End Site`.
    pub is_end_site: bool,
    /// 1-based line of its ROOT / JOINT / End keyword.
    pub line: usize,
}

/// What the parser expects next inside the current joint.
struct Open {
    joint: usize,
    has_offset: bool,
}

/// Parses the tokens of the hierarchy section (everything before `MOTION`).
/// `end_line` is the line reported when the tokens run out.
pub(super) fn parse_hierarchy(toks: &[Tok<'_>], end_line: usize) -> Result<Vec<RawJoint>> {
    let mut it = 0usize;
    let first = toks
        .first()
        .ok_or_else(|| Error::parse(at(end_line.max(1)), "empty file: expected 'HIERARCHY'"))?;
    if !first.s.eq_ignore_ascii_case("HIERARCHY") {
        return Err(Error::parse(
            at(first.line),
            format!(
                "expected 'HIERARCHY', found '{}': not a BVH file",
                excerpt(first.s)
            ),
        ));
    }
    it += 1;
    let mut joints: Vec<RawJoint> = Vec::new();
    let mut stack: Vec<Open> = Vec::new();
    while it < toks.len() {
        let t = toks[it];
        let kw = t.s.to_ascii_lowercase();
        it += 1;
        let is_end = (kw == "end"
            && toks
                .get(it)
                .is_some_and(|n| n.s.eq_ignore_ascii_case("site")))
            || kw == "endsite";
        if kw == "root" || kw == "joint" || is_end {
            if kw == "root" && !stack.is_empty() {
                return Err(Error::parse(
                    at(t.line),
                    "ROOT inside another joint (missing '}'?)",
                ));
            }
            if kw != "root" && stack.is_empty() {
                return Err(Error::parse(
                    at(t.line),
                    format!("'{}' outside any ROOT", excerpt(t.s)),
                ));
            }
            if joints.len() >= MAX_JOINTS {
                return Err(Error::unsupported(
                    at(t.line),
                    format!("more than {MAX_JOINTS} joints"),
                ));
            }
            let parent = stack.last().map(|o| o.joint);
            if let Some(p) = parent {
                if joints[p].is_end_site {
                    return Err(Error::parse(at(t.line), "an End Site cannot have children"));
                }
            }
            let name = if is_end {
                if kw == "end" {
                    it += 1; // "Site"
                }
                format!("{}_end", parent.map_or("", |p| joints[p].name.as_str()))
            } else {
                let mut parts = Vec::new();
                while it < toks.len() && toks[it].line == t.line && toks[it].s != "{" {
                    parts.push(toks[it].s);
                    it += 1;
                }
                if parts.is_empty() {
                    return Err(Error::parse(
                        at(t.line),
                        format!("{} without a name", t.s.to_ascii_uppercase()),
                    ));
                }
                parts.join(" ")
            };
            match toks.get(it) {
                Some(b) if b.s == "{" => it += 1,
                Some(b) => {
                    return Err(Error::parse(
                        at(b.line),
                        format!(
                            "expected '{{' after '{}', found '{}'",
                            excerpt(&name),
                            excerpt(b.s)
                        ),
                    ))
                }
                None => {
                    return Err(Error::parse(
                        at(end_line),
                        format!("hierarchy ends before the '{{' of '{}'", excerpt(&name)),
                    ))
                }
            }
            joints.push(RawJoint {
                name,
                parent,
                offset: DVec3::ZERO,
                channels: Vec::new(),
                is_end_site: is_end,
                line: t.line,
            });
            stack.push(Open {
                joint: joints.len() - 1,
                has_offset: false,
            });
            continue;
        }
        let Some(open) = stack.last_mut() else {
            return Err(Error::parse(
                at(t.line),
                format!("expected 'ROOT' or 'MOTION', found '{}'", excerpt(t.s)),
            ));
        };
        let j = open.joint;
        match kw.as_str() {
            "offset" => {
                if open.has_offset {
                    return Err(Error::parse(
                        at(t.line),
                        format!("second OFFSET in '{}'", excerpt(&joints[j].name)),
                    ));
                }
                let mut v = [0.0; 3];
                for c in &mut v {
                    let n = toks.get(it).ok_or_else(|| {
                        Error::parse(at(end_line), "hierarchy ends inside an OFFSET")
                    })?;
                    *c = number(n.s, n.line, "OFFSET value")?;
                    it += 1;
                }
                joints[j].offset = DVec3::from_array(v);
                open.has_offset = true;
            }
            "channels" => {
                if joints[j].is_end_site {
                    return Err(Error::parse(at(t.line), "an End Site cannot have CHANNELS"));
                }
                if !joints[j].channels.is_empty() {
                    return Err(Error::parse(
                        at(t.line),
                        format!("second CHANNELS in '{}'", excerpt(&joints[j].name)),
                    ));
                }
                let n_tok = toks
                    .get(it)
                    .filter(|n| n.line == t.line)
                    .ok_or_else(|| Error::parse(at(t.line), "CHANNELS without a count"))?;
                it += 1;
                let count: usize = n_tok.s.parse().map_err(|_| {
                    Error::parse(
                        at(t.line),
                        format!(
                            "CHANNELS count '{}' is not a whole number",
                            excerpt(n_tok.s)
                        ),
                    )
                })?;
                let mut chans = Vec::new();
                while it < toks.len() && toks[it].line == t.line {
                    let c = Channel::from_name(toks[it].s).ok_or_else(|| {
                        Error::unsupported(
                            at(t.line),
                            format!(
                                "unknown channel '{}' (expected X/Y/Z position or rotation)",
                                excerpt(toks[it].s)
                            ),
                        )
                    })?;
                    chans.push(c);
                    it += 1;
                }
                if chans.len() != count {
                    return Err(Error::parse(
                        at(t.line),
                        format!(
                            "CHANNELS declares {count} channels but names {}",
                            chans.len()
                        ),
                    ));
                }
                joints[j].channels = chans;
            }
            "}" => {
                if !open.has_offset {
                    return Err(Error::parse(
                        at(t.line),
                        format!("'{}' has no OFFSET", excerpt(&joints[j].name)),
                    ));
                }
                stack.pop();
            }
            _ => {
                return Err(Error::parse(
                    at(t.line),
                    format!(
                        "unexpected '{}' in '{}'",
                        excerpt(t.s),
                        excerpt(&joints[j].name)
                    ),
                ))
            }
        }
    }
    if let Some(open) = stack.last() {
        return Err(Error::parse(
            at(end_line),
            format!(
                "hierarchy is truncated: '{}' (line {}) is not closed by '}}'",
                excerpt(&joints[open.joint].name),
                joints[open.joint].line
            ),
        ));
    }
    if joints.is_empty() {
        return Err(Error::parse(at(end_line), "the hierarchy declares no ROOT"));
    }
    Ok(joints)
}

#[cfg(test)]
mod tests {
    use super::super::lex::{split_lines, tokens};
    use super::*;

    fn h(text: &str) -> Result<Vec<RawJoint>> {
        let lines = split_lines(text);
        parse_hierarchy(&tokens(&lines, 1), lines.len().max(1))
    }

    #[test]
    fn reads_nested_joints_end_sites_and_channels_any_case() {
        let j = h("hierarchy\nRoot hips {\n offset 0 1 0\n channels 6 XPOSITION Yposition Zposition zrotation Xrotation Yrotation\n JOINT spine\n {\n\tOFFSET 0\t2 0\n\tCHANNELS 3 Xrotation Yrotation Zrotation\n\tEnd Site\n\t{ OFFSET 0 0.5 0 }\n }\n}\n")
            .unwrap();
        assert_eq!(j.len(), 3);
        assert_eq!(
            (j[0].name.as_str(), j[1].name.as_str(), j[2].name.as_str()),
            ("hips", "spine", "spine_end")
        );
        assert_eq!(j[1].parent, Some(0));
        assert_eq!(j[2].parent, Some(1));
        assert!(j[2].is_end_site);
        assert_eq!(j[0].channels[3], Channel::Rotation(2));
        assert_eq!(j[1].offset, DVec3::new(0.0, 2.0, 0.0));
    }

    #[test]
    fn errors_name_the_line() {
        let cases: &[(&str, &str)] = &[
            (
                "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\n",
                "BVH line 4: hierarchy is truncated",
            ),
            (
                "HIERARCHY\nROOT a\n{\nOFFSET 0 x 0\n}\n",
                "BVH line 4: OFFSET value 'x' is not a number",
            ),
            (
                "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation\n}\n",
                "BVH line 5: CHANNELS declares 3 channels but names 2",
            ),
            (
                "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Wrotation\n}\n",
                "BVH line 5: unknown channel",
            ),
            (
                "HIERARCHY\nROOT a\n{\nCHANNELS 0\n}\n",
                "BVH line 5: 'a' has no OFFSET",
            ),
            (
                "HIERARCHY\nROOT a\n{\nOFFSET 0 nan 0\n}\n",
                "BVH line 4: OFFSET value 'nan' is not a finite",
            ),
            (
                "HIERARCHY\nJOINT a\n{\n}\n",
                "BVH line 2: 'JOINT' outside any ROOT",
            ),
            ("\u{7f}ELF\n", "BVH line 1: expected 'HIERARCHY'"),
            ("HIERARCHY\n", "BVH line 1: the hierarchy declares no ROOT"),
        ];
        for (text, want) in cases {
            let e = h(text).unwrap_err().to_string();
            assert!(e.starts_with(want), "{text:?}: got {e}");
        }
    }

    #[test]
    fn joint_cap_is_enforced() {
        let mut s = String::from("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\n");
        for i in 0..MAX_JOINTS {
            s.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 1 0\n}}\n"));
        }
        s.push_str("}\n");
        let e = h(&s).unwrap_err();
        assert!(e.message.contains("more than 10000 joints"), "{e}");
    }
}
