//! XML reading: nesting depth, elements, line numbers, numbers and vectors, attribute access with typed errors.

use super::{Node, RigError, Source, MAX_DEPTH};
use crate::pneumatics::params::ParamDef;
use crate::rig::gate;

/// Rejects nesting deeper than [`MAX_DEPTH`] with a linear scan of the raw text (comments,
/// CDATA, processing instructions, declarations and quoted attribute values are skipped).
// A hand-written, non-recursive tag scanner (the guard that runs before
// any XML parser); its states are in one loop.
pub(super) fn check_depth(text: &str, file: &str) -> Result<(), RigError> {
    let b = text.as_bytes();
    let n = b.len();
    let find = |from: usize, pat: &[u8]| -> usize {
        if from >= n {
            return n;
        }
        b[from..]
            .windows(pat.len())
            .position(|w| w == pat)
            .map_or(n, |p| from + p + pat.len())
    };
    let mut i = 0;
    let mut depth = 0usize;
    while i < n {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &b[i..];
        if rest.starts_with(b"<!--") {
            i = find(i + 4, b"-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i = find(i + 9, b"]]>");
        } else if rest.starts_with(b"<?") {
            i = find(i + 2, b"?>");
        } else if rest.starts_with(b"<!") {
            let mut j = i + 2;
            let mut brackets = 0usize;
            while j < n {
                match b[j] {
                    b'[' => brackets += 1,
                    b']' => brackets = brackets.saturating_sub(1),
                    b'>' if brackets == 0 => break,
                    _ => {}
                }
                j += 1;
            }
            i = j + 1;
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            i = find(i + 2, b">");
        } else {
            let mut j = i + 1;
            let mut quote: Option<u8> = None;
            while j < n {
                let c = b[j];
                match quote {
                    Some(q) if c == q => quote = None,
                    Some(_) => {}
                    None => match c {
                        b'"' | b'\'' => quote = Some(c),
                        b'>' => break,
                        _ => {}
                    },
                }
                j += 1;
            }
            let self_closing = j < n && j > i + 1 && b[j - 1] == b'/';
            if !self_closing {
                depth += 1;
                if depth > MAX_DEPTH {
                    let before = &text[..i];
                    let line = before.bytes().filter(|&c| c == b'\n').count() + 1;
                    let col_start = before.rfind('\n').map_or(0, |p| p + 1);
                    let column = text[col_start..i].chars().count() + 1;
                    let tag_end = b[i + 1..]
                        .iter()
                        .position(|c| c.is_ascii_whitespace() || matches!(c, b'/' | b'>'))
                        .map_or(n, |p| i + 1 + p)
                        .min(i + 1 + 64);
                    let element = String::from_utf8_lossy(&b[i + 1..tag_end]).into_owned();
                    return Err(RigError::TooDeep {
                        file: file.to_string(),
                        line: u32::try_from(line).unwrap_or(u32::MAX),
                        column: u32::try_from(column).unwrap_or(u32::MAX),
                        element,
                        limit: MAX_DEPTH,
                    });
                }
            }
            i = j + 1;
        }
    }
    Ok(())
}

pub(super) fn elements<'a, 'i>(n: Node<'a, 'i>) -> impl Iterator<Item = Node<'a, 'i>> {
    n.children().filter(|c| c.is_element())
}

pub(super) fn line_of(n: Node) -> u32 {
    n.document().text_pos_at(n.range().start).row
}

/// An [`RigError::Invalid`] located at `node`.
pub(super) fn bad(
    file: &str,
    node: Node,
    element: &str,
    name: &str,
    attribute: &str,
    message: String,
) -> RigError {
    RigError::Invalid {
        file: file.to_string(),
        element: element.to_string(),
        name: name.to_string(),
        attribute: attribute.to_string(),
        message: format!("{message} (line {})", line_of(node)),
    }
}

/// Largest magnitude of a number in a rig file: the numeric gate's
/// [`MAX_MAGNITUDE`](crate::rig::gate::MAX_MAGNITUDE) (1e30), because Rapier computes in `f32`
/// and a larger value (e.g. a mass of 1e40 kg) would silently become infinite there.
pub const MAX_NUMBER_MAGNITUDE: f64 = gate::MAX_MAGNITUDE;

/// A finite number, any magnitude.
fn parse_finite(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("`{s}` is not a finite number")),
        Err(_) => Err(format!("`{s}` is not a number")),
    }
}

/// A finite number within [`MAX_NUMBER_MAGNITUDE`], the ceiling of every number of a rig file
/// (those that reach Rapier pass their own gate function as well, `gated`).
pub(super) fn parse_number(s: &str) -> Result<f64, String> {
    let v = parse_finite(s)?;
    if v.abs() <= MAX_NUMBER_MAGNITUDE {
        Ok(v)
    } else {
        Err(format!(
            "`{s}`: {v:e} exceeds {MAX_NUMBER_MAGNITUDE:e} in magnitude, the largest number a \
             rig file may hold"
        ))
    }
}

pub(super) fn parse_vec<const N: usize>(s: &str) -> Result<[f64; N], String> {
    let tokens: Vec<&str> = s.split_whitespace().collect();
    if tokens.len() != N {
        return Err(format!(
            "expected {N} numbers, found {} in `{s}`",
            tokens.len()
        ));
    }
    let mut out = [0.0; N];
    for (o, t) in out.iter_mut().zip(&tokens) {
        *o = parse_number(t).map_err(|m| format!("{m} (in `{s}`)"))?;
    }
    Ok(out)
}

/// Context for errors about a sub-element of a named URDF element.
#[derive(Clone, Copy)]
pub(super) struct At<'f> {
    pub(super) file: &'f str,
    pub(super) element: &'static str,
    pub(super) name: &'f str,
}

impl At<'_> {
    pub(super) fn err(&self, node: Node, attribute: &str, message: String) -> RigError {
        bad(self.file, node, self.element, self.name, attribute, message)
    }

    /// The only `<tag>` child of `parent`, if any.
    pub(super) fn single<'a, 'i>(
        &self,
        parent: Node<'a, 'i>,
        tag: &str,
    ) -> Result<Option<Node<'a, 'i>>, RigError> {
        let mut it = elements(parent).filter(|c| c.has_tag_name(tag));
        let first = it.next();
        if let Some(second) = it.next() {
            return Err(self.err(second, tag, format!("more than one <{tag}>")));
        }
        Ok(first)
    }

    /// The only `<tag>` child of `parent`, required.
    pub(super) fn required<'a, 'i>(
        &self,
        parent: Node<'a, 'i>,
        tag: &str,
    ) -> Result<Node<'a, 'i>, RigError> {
        self.single(parent, tag)?.ok_or_else(|| {
            self.err(
                parent,
                tag,
                format!("<{}> has no <{tag}>", parent.tag_name().name()),
            )
        })
    }

    pub(super) fn num(&self, node: Node, attr: &str) -> Result<Option<f64>, RigError> {
        match node.attribute(attr) {
            None => Ok(None),
            Some(s) => parse_number(s).map(Some).map_err(|m| {
                self.err(
                    node,
                    attr,
                    format!("<{} {attr}>: {m}", node.tag_name().name()),
                )
            }),
        }
    }

    pub(super) fn req_num(&self, node: Node, attr: &str) -> Result<f64, RigError> {
        self.num(node, attr)?.ok_or_else(|| {
            self.err(
                node,
                attr,
                format!("<{}> has no `{attr}` attribute", node.tag_name().name()),
            )
        })
    }

    pub(super) fn vec3(&self, node: Node, attr: &str) -> Result<Option<[f64; 3]>, RigError> {
        match node.attribute(attr) {
            None => Ok(None),
            Some(s) => parse_vec::<3>(s).map(Some).map_err(|m| {
                self.err(
                    node,
                    attr,
                    format!("<{} {attr}>: {m}", node.tag_name().name()),
                )
            }),
        }
    }

    /// `<origin xyz rpy>` child of `parent` (zeros when absent).
    pub(super) fn origin(&self, parent: Node) -> Result<([f64; 3], [f64; 3]), RigError> {
        let Some(o) = self.single(parent, "origin")? else {
            return Ok(([0.0; 3], [0.0; 3]));
        };
        if o.attribute("quat_xyzw").is_some() {
            return Err(self.err(
                o,
                "quat_xyzw",
                "<origin quat_xyzw> is not supported by this loader; use `rpy`".into(),
            ));
        }
        let xyz = self.vec3(o, "xyz")?.unwrap_or([0.0; 3]);
        for c in xyz {
            self.gated(o, "xyz", c, gate::position)?;
        }
        let rpy = self.vec3(o, "rpy")?.unwrap_or([0.0; 3]);
        for c in rpy {
            self.gated(o, "rpy", c, gate::angle)?;
        }
        Ok((xyz, rpy))
    }

    /// `v`, attribute `attr` of `node`, through the numeric gate `g` ([`crate::rig::gate`]).
    pub(super) fn gated(
        &self,
        node: Node,
        attr: &str,
        v: f64,
        g: fn(f64) -> Result<(), String>,
    ) -> Result<f64, RigError> {
        g(v).map(|()| v).map_err(|m| {
            self.err(
                node,
                attr,
                format!("<{} {attr}>: {m}", node.tag_name().name()),
            )
        })
    }
}

// ---------------------------------------------------------------------------------------------
// URDF part
// ---------------------------------------------------------------------------------------------

pub(super) fn required_name(
    file: &str,
    node: Node,
    element: &'static str,
) -> Result<String, RigError> {
    match node.attribute("name") {
        Some(n) if !n.trim().is_empty() => Ok(n.to_string()),
        _ => Err(bad(
            file,
            node,
            element,
            "",
            "name",
            format!("<{element}> without a `name` attribute"),
        )),
    }
}

/// One element of the circuit, with its attributes checked against a whitelist.
pub(super) struct El<'a, 'i, 'f> {
    pub(super) file: &'f str,
    pub(super) node: Node<'a, 'i>,
    pub(super) kind: &'static str,
    pub(super) name: String,
}

impl<'a, 'i, 'f> El<'a, 'i, 'f> {
    /// Checks `node`'s attributes against `allowed` (plus `name` when `named`) and that it has
    /// no child elements or text.
    pub(super) fn new(
        file: &'f str,
        node: Node<'a, 'i>,
        kind: &'static str,
        named: bool,
        allowed: &[&str],
    ) -> Result<Self, RigError> {
        let name = if named {
            required_name(file, node, kind)?
        } else {
            String::new()
        };
        let el = El {
            file,
            node,
            kind,
            name,
        };
        for a in node.attributes() {
            let an = a.name();
            if !(allowed.contains(&an) || (named && an == "name")) {
                let mut list: Vec<&str> = allowed.to_vec();
                if named {
                    list.insert(0, "name");
                }
                return Err(el.err(
                    an,
                    format!("unknown attribute; <{kind}> takes {}", list.join(", ")),
                ));
            }
        }
        if kind != "pneumatic_circuit" {
            for c in node.children() {
                if c.is_element() {
                    return Err(el.err(
                        c.tag_name().name(),
                        format!("unexpected child element <{}>", c.tag_name().name()),
                    ));
                }
                if c.is_text() && c.text().is_some_and(|t| !t.trim().is_empty()) {
                    return Err(el.err("text", "unexpected text content".into()));
                }
            }
        }
        Ok(el)
    }

    pub(super) fn err(&self, attribute: &str, message: String) -> RigError {
        bad(
            self.file, self.node, self.kind, &self.name, attribute, message,
        )
    }

    pub(super) fn source(&self, attribute: &str) -> Source {
        if self.name.is_empty() {
            Source::Rig(format!("{}: <{}> {attribute}", self.file, self.kind))
        } else {
            Source::Rig(format!(
                "{}: <{} name=\"{}\"> {attribute}",
                self.file, self.kind, self.name
            ))
        }
    }

    pub(super) fn opt(&self, attr: &str) -> Option<&'a str> {
        self.node.attribute(attr)
    }

    pub(super) fn req(&self, attr: &str) -> Result<String, RigError> {
        match self.node.attribute(attr) {
            Some(v) if !v.trim().is_empty() => Ok(v.to_string()),
            Some(_) => Err(self.err(attr, "empty value".into())),
            None => Err(self.err(attr, "missing required attribute".into())),
        }
    }

    pub(super) fn num(&self, attr: &str) -> Result<Option<f64>, RigError> {
        match self.node.attribute(attr) {
            None => Ok(None),
            Some(s) => parse_number(s).map(Some).map_err(|m| self.err(attr, m)),
        }
    }

    pub(super) fn req_num(&self, attr: &str) -> Result<f64, RigError> {
        self.num(attr)?
            .ok_or_else(|| self.err(attr, "missing required attribute".into()))
    }

    /// Reads the attribute of every row of a component's parameter `table` that the element
    /// gives into `spec`, with a `Rig` source, in table order; the others keep `spec`'s value.
    /// A row absent from `spec`'s configuration (`P_eq` left to be solved) is parsed, a bad
    /// number being an error, but not stored.
    pub(super) fn read_params<T>(
        &self,
        table: &[ParamDef<T>],
        spec: &mut T,
    ) -> Result<(), RigError> {
        for d in table {
            let Some(attr) = d.attr else { continue };
            let x = self.opt(attr).map(parse_finite).transpose();
            let x = x.map_err(|m| self.err(attr, m))?;
            if let Some(x) = x {
                // The row's own physical bound, named with its unit, before anything else.
                if !d.bound.admits(x) {
                    let bound = d.bound.describe();
                    return Err(self.err(attr, format!("{x:e} {} must be {bound}", d.unit)));
                }
                if let Some(p) = (d.field)(spec) {
                    p.set(x, self.source(attr));
                }
            }
        }
        Ok(())
    }
}
