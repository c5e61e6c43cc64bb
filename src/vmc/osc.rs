//! A small Open Sound Control 1.0 codec: messages and bundles, decoded
//! without copying (addresses, strings and blobs borrow the packet) and
//! encoded into a reused byte buffer.
//!
//! Format (OSC 1.0 specification, <https://opensoundcontrol.stanford.edu/spec-1_0.html>):
//! every field is big-endian and padded to a multiple of 4 bytes. A
//! *message* is an OSC-string address (`/…`, NUL-terminated, padded), an
//! OSC-string type tag (`,` then one character per argument) and the
//! arguments. A *bundle* is the OSC-string `#bundle`, a 64-bit time tag and
//! elements, each an `int32` size (a multiple of 4) followed by a message or
//! a bundle.
//!
//! Why not `rosc`: VMC needs only this much (VMC senders use `i`, `f`, `s`);
//! decoding here borrows the packet instead of allocating a `String` per
//! address and argument, errors carry the byte offset, nesting depth is
//! bounded, and the pure core keeps no extra dependency. `rosc` 0.11 is a
//! dev-dependency: the tests check this codec against it as an independent
//! implementation, in both directions.
//!
//! Supported argument tags: `i f s S b h d t c r m T F N I`. Arrays (`[ ]`)
//! and unknown tags are [`crate::ErrorKind::Unsupported`] errors; anything
//! truncated or malformed is a [`crate::ErrorKind::Parse`] error naming the
//! byte offset. Nothing panics on any input (tested by mutation).

use crate::error::{Error, Result};

/// Deepest bundle nesting accepted (a hostile packet cannot recurse further).
pub const MAX_BUNDLE_DEPTH: usize = 8;

/// The 8 bytes that open a bundle (`"#bundle"` and its NUL).
pub const BUNDLE_TAG: &[u8; 8] = b"#bundle\0";

/// The OSC time tag meaning "immediately" (NTP format, seconds since 1900 in
/// the high 32 bits, fraction in the low 32 bits).
pub const TIME_IMMEDIATELY: u64 = 1;

/// One OSC argument. Strings and blobs borrow the packet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OscArg<'a> {
    /// `i`: 32-bit signed integer.
    Int(i32),
    /// `f`: 32-bit IEEE float.
    Float(f32),
    /// `s` (or `S`, symbol): a string (UTF-8 checked).
    Str(&'a str),
    /// `b`: a blob of bytes.
    Blob(&'a [u8]),
    /// `h`: 64-bit signed integer.
    Long(i64),
    /// `d`: 64-bit float.
    Double(f64),
    /// `t`: a time tag.
    Time(u64),
    /// `c`: an ASCII character sent as 32 bits.
    Char(u32),
    /// `r`: a 32-bit RGBA colour.
    Color(u32),
    /// `m`: a 4-byte MIDI message.
    Midi([u8; 4]),
    /// `T` / `F`: a boolean carried by the tag alone.
    Bool(bool),
    /// `N`: nil.
    Nil,
    /// `I`: infinitum (impulse).
    Inf,
}

impl OscArg<'_> {
    /// The number as `f32` for `f`, `i`, `d`, `h` (VMC senders are not all
    /// consistent about int vs float), else `None`.
    pub fn as_f32(&self) -> Option<f32> {
        match *self {
            OscArg::Float(v) => Some(v),
            OscArg::Int(v) => Some(v as f32),
            OscArg::Double(v) => Some(v as f32),
            OscArg::Long(v) => Some(v as f32),
            _ => None,
        }
    }
    /// The number as `i32` for `i`, `h` (in range), `T`/`F` (1/0), else `None`.
    pub fn as_i32(&self) -> Option<i32> {
        match *self {
            OscArg::Int(v) => Some(v),
            OscArg::Long(v) => i32::try_from(v).ok(),
            OscArg::Bool(b) => Some(b as i32),
            _ => None,
        }
    }
    /// The string of `s` / `S`.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            OscArg::Str(s) => Some(s),
            _ => None,
        }
    }
    /// The type-tag character of this argument.
    pub fn tag(&self) -> u8 {
        match self {
            OscArg::Int(_) => b'i',
            OscArg::Float(_) => b'f',
            OscArg::Str(_) => b's',
            OscArg::Blob(_) => b'b',
            OscArg::Long(_) => b'h',
            OscArg::Double(_) => b'd',
            OscArg::Time(_) => b't',
            OscArg::Char(_) => b'c',
            OscArg::Color(_) => b'r',
            OscArg::Midi(_) => b'm',
            OscArg::Bool(true) => b'T',
            OscArg::Bool(false) => b'F',
            OscArg::Nil => b'N',
            OscArg::Inf => b'I',
        }
    }
}

/// One decoded message; `args` borrow the packet.
#[derive(Clone, Debug, PartialEq)]
pub struct OscMessage<'a> {
    /// The address pattern, e.g. `/VMC/Ext/Bone/Pos`.
    pub address: &'a str,
    /// The arguments in order.
    pub args: Vec<OscArg<'a>>,
}

/// What [`decode_packet`] reports to its visitor, in packet order.
#[derive(Clone, Debug, PartialEq)]
pub enum OscEvent<'a> {
    /// A bundle opens (its time tag), at the given depth (1 = outermost).
    BundleStart {
        /// The bundle's time tag.
        time: u64,
        /// Nesting depth, 1 for a top-level bundle.
        depth: usize,
    },
    /// A message.
    Message(OscMessage<'a>),
    /// The bundle opened by the matching `BundleStart` ends.
    BundleEnd {
        /// Nesting depth, 1 for a top-level bundle.
        depth: usize,
    },
}

fn perr(offset: usize, msg: impl Into<String>) -> Error {
    Error::parse(format!("OSC packet byte {offset}"), msg)
}

/// A bounds-checked big-endian reader over one packet.
struct Reader<'a> {
    bytes: &'a [u8],
    /// Offset of `bytes[0]` in the whole packet (for error messages).
    base: usize,
    pos: usize,
}

impl<'a> Reader<'a> {
    fn at(&self) -> usize {
        self.base + self.pos
    }
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| {
                perr(
                    self.at(),
                    format!(
                        "{what} needs {n} bytes, {} left",
                        self.bytes.len() - self.pos
                    ),
                )
            })?;
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn u32(&mut self, what: &str) -> Result<u32> {
        let b = self.take(4, what)?;
        Ok(u32::from_be_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn u64(&mut self, what: &str) -> Result<u64> {
        let b = self.take(8, what)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_be_bytes(a))
    }
    /// An OSC-string: bytes up to a NUL, then padding to 4 (the NUL counts).
    fn string(&mut self, what: &str) -> Result<&'a str> {
        let start = self.pos;
        let rest = &self.bytes[start..];
        let nul = rest.iter().position(|&c| c == 0).ok_or_else(|| {
            perr(
                self.at(),
                format!("{what} has no terminating NUL before the end"),
            )
        })?;
        let padded = (nul + 4) & !3;
        if padded > rest.len() {
            return Err(perr(self.at(), format!("{what} padding runs past the end")));
        }
        let s = std::str::from_utf8(&rest[..nul])
            .map_err(|_| perr(self.at(), format!("{what} is not UTF-8")))?;
        self.pos = start + padded;
        Ok(s)
    }
    fn blob(&mut self) -> Result<&'a [u8]> {
        let at = self.at();
        let n = self.u32("blob size")? as usize;
        if n > self.bytes.len() {
            return Err(perr(at, format!("blob size {n} exceeds the packet")));
        }
        let padded = (n + 3) & !3;
        let b = self.take(padded, "blob")?;
        Ok(&b[..n])
    }
}

/// Decodes one message (not a bundle) from `bytes`; `base` is its offset in
/// the whole packet, for error messages.
fn decode_message(bytes: &[u8], base: usize) -> Result<OscMessage<'_>> {
    let mut r = Reader {
        bytes,
        base,
        pos: 0,
    };
    let address = r.string("address")?;
    if !address.starts_with('/') {
        return Err(perr(
            base,
            format!("address '{address}' does not start with '/'"),
        ));
    }
    let mut args = Vec::new();
    if r.pos == bytes.len() {
        // OSC 1.0 lets very old senders omit the type tag string: no arguments.
        return Ok(OscMessage { address, args });
    }
    let tag_at = r.at();
    let tags = r.string("type tag")?;
    let Some(tags) = tags.strip_prefix(',') else {
        return Err(perr(
            tag_at,
            format!("type tag '{tags}' does not start with ','"),
        ));
    };
    args.reserve(tags.len());
    for (k, t) in tags.bytes().enumerate() {
        let what = |name: &str| format!("argument {k} ('{}', {name})", t as char);
        let arg = match t {
            b'i' => OscArg::Int(r.u32(&what("int32"))? as i32),
            b'f' => OscArg::Float(f32::from_bits(r.u32(&what("float32"))?)),
            b's' | b'S' => OscArg::Str(r.string(&what("string"))?),
            b'b' => OscArg::Blob(r.blob()?),
            b'h' => OscArg::Long(r.u64(&what("int64"))? as i64),
            b'd' => OscArg::Double(f64::from_bits(r.u64(&what("float64"))?)),
            b't' => OscArg::Time(r.u64(&what("time tag"))?),
            b'c' => OscArg::Char(r.u32(&what("char"))?),
            b'r' => OscArg::Color(r.u32(&what("colour"))?),
            b'm' => {
                let b = r.take(4, &what("MIDI"))?;
                OscArg::Midi([b[0], b[1], b[2], b[3]])
            }
            b'T' => OscArg::Bool(true),
            b'F' => OscArg::Bool(false),
            b'N' => OscArg::Nil,
            b'I' => OscArg::Inf,
            b'[' | b']' => {
                return Err(Error::unsupported(
                    format!("OSC packet byte {tag_at}, message '{address}'"),
                    "array arguments ('[' … ']') are not supported",
                ))
            }
            other => {
                return Err(Error::unsupported(
                    format!("OSC packet byte {tag_at}, message '{address}'"),
                    format!("unknown argument type tag '{}'", other.escape_ascii()),
                ))
            }
        };
        args.push(arg);
    }
    if r.pos != bytes.len() {
        return Err(perr(
            r.at(),
            format!(
                "message '{address}' has {} bytes after its arguments",
                bytes.len() - r.pos
            ),
        ));
    }
    Ok(OscMessage { address, args })
}

fn decode_at<'a>(
    bytes: &'a [u8],
    base: usize,
    depth: usize,
    visit: &mut dyn FnMut(OscEvent<'a>),
) -> Result<()> {
    if bytes.is_empty() {
        return Err(perr(base, "empty packet"));
    }
    if bytes.len() % 4 != 0 {
        return Err(perr(
            base,
            format!("size {} is not a multiple of 4", bytes.len()),
        ));
    }
    if bytes.first() != Some(&b'#') {
        visit(OscEvent::Message(decode_message(bytes, base)?));
        return Ok(());
    }
    if bytes.len() < 16 || &bytes[..8] != BUNDLE_TAG {
        return Err(perr(
            base,
            "starts with '#' but is not a '#bundle' with a time tag",
        ));
    }
    let depth = depth + 1;
    if depth > MAX_BUNDLE_DEPTH {
        return Err(perr(
            base,
            format!("bundles nested deeper than {MAX_BUNDLE_DEPTH}"),
        ));
    }
    let mut r = Reader {
        bytes,
        base,
        pos: 8,
    };
    let time = r.u64("time tag")?;
    visit(OscEvent::BundleStart { time, depth });
    while r.pos < bytes.len() {
        let at = r.at();
        let n = r.u32("bundle element size")? as usize;
        if n == 0 || n % 4 != 0 {
            return Err(perr(
                at,
                format!("bundle element size {n} is not a positive multiple of 4"),
            ));
        }
        let inner_base = r.at();
        let inner = r.take(n, "bundle element")?;
        decode_at(inner, inner_base, depth, visit)?;
    }
    visit(OscEvent::BundleEnd { depth });
    Ok(())
}

/// Decodes a whole OSC packet (one UDP datagram), calling `visit` for every
/// bundle start/end and message in order.
///
/// On error the visitor may already have seen the events before the bad
/// part; the error names the byte offset and what is wrong. Never panics.
pub fn decode_packet<'a>(bytes: &'a [u8], mut visit: impl FnMut(OscEvent<'a>)) -> Result<()> {
    decode_at(bytes, 0, 0, &mut visit)
}

/// Decodes a packet into its messages only (bundles flattened), for tests and
/// simple tools. Allocates.
pub fn decode_messages(bytes: &[u8]) -> Result<Vec<OscMessage<'_>>> {
    let mut out = Vec::new();
    decode_packet(bytes, |e| {
        if let OscEvent::Message(m) = e {
            out.push(m)
        }
    })?;
    Ok(out)
}

/// Writes OSC packets into a byte buffer (reused across packets: call
/// [`OscWriter::clear`]). Bundles nest with [`OscWriter::begin_bundle`] /
/// [`OscWriter::end_bundle`].
#[derive(Clone, Debug, Default)]
pub struct OscWriter {
    buf: Vec<u8>,
    /// Offsets of the size fields of the open bundles' current elements.
    open: Vec<usize>,
}

fn push_string(buf: &mut Vec<u8>, s: &str) {
    buf.extend_from_slice(s.as_bytes());
    let pad = 4 - (s.len() % 4);
    buf.extend(std::iter::repeat_n(0u8, pad));
}

impl OscWriter {
    /// An empty writer.
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets the written bytes (keeps the allocation).
    pub fn clear(&mut self) {
        self.buf.clear();
        self.open.clear();
    }

    /// The bytes written so far (a complete packet once every bundle is closed).
    pub fn bytes(&self) -> &[u8] {
        &self.buf
    }

    /// Opens a bundle with time tag `time` (as an element of the enclosing
    /// bundle, if any).
    pub fn begin_bundle(&mut self, time: u64) {
        self.begin_element();
        self.buf.extend_from_slice(BUNDLE_TAG);
        self.buf.extend_from_slice(&time.to_be_bytes());
        self.open.push(usize::MAX); // marks a bundle level
    }

    /// Closes the innermost open bundle.
    ///
    /// # Panics
    /// If no bundle is open (a programming error, not an input error).
    pub fn end_bundle(&mut self) {
        let marker = self.open.pop();
        assert_eq!(marker, Some(usize::MAX), "end_bundle without begin_bundle");
        self.end_element();
    }

    fn begin_element(&mut self) {
        if self.open.last() == Some(&usize::MAX) {
            self.open.push(self.buf.len());
            self.buf.extend_from_slice(&[0; 4]);
        }
    }

    fn end_element(&mut self) {
        // Inside a bundle, the element's size field is the last entry.
        if let Some(&at) = self.open.last() {
            if at != usize::MAX {
                self.open.pop();
                let n = (self.buf.len() - at - 4) as u32;
                self.buf[at..at + 4].copy_from_slice(&n.to_be_bytes());
            }
        }
    }

    /// The encoded size in bytes of a message (without the bundle element's
    /// 4-byte size field): what [`OscWriter::message`] would append.
    pub fn message_len(address: &str, args: &[OscArg<'_>]) -> usize {
        let padded = |n: usize| (n + 4) & !3; // NUL-terminated, padded to 4
        let mut n = padded(address.len()) + padded(1 + args.len());
        for a in args {
            n += match a {
                OscArg::Str(s) => padded(s.len()),
                OscArg::Blob(b) => 4 + ((b.len() + 3) & !3),
                OscArg::Long(_) | OscArg::Double(_) | OscArg::Time(_) => 8,
                OscArg::Bool(_) | OscArg::Nil | OscArg::Inf => 0,
                _ => 4,
            };
        }
        n
    }

    /// Writes one message (as an element of the open bundle, if any).
    ///
    /// `address` should start with `/`; strings must not contain NUL (a NUL
    /// would end them early on the receiving side; debug-asserted).
    pub fn message(&mut self, address: &str, args: &[OscArg<'_>]) {
        debug_assert!(address.starts_with('/'), "OSC address '{address}'");
        self.begin_element();
        push_string(&mut self.buf, address);
        self.buf.push(b',');
        for a in args {
            self.buf.push(a.tag());
        }
        let tag_len = 1 + args.len();
        self.buf.extend(std::iter::repeat_n(0u8, 4 - (tag_len % 4)));
        for a in args {
            match *a {
                OscArg::Int(v) => self.buf.extend_from_slice(&v.to_be_bytes()),
                OscArg::Float(v) => self.buf.extend_from_slice(&v.to_bits().to_be_bytes()),
                OscArg::Str(s) => {
                    debug_assert!(!s.contains('\0'));
                    push_string(&mut self.buf, s)
                }
                OscArg::Blob(b) => {
                    self.buf.extend_from_slice(&(b.len() as u32).to_be_bytes());
                    self.buf.extend_from_slice(b);
                    let pad = (4 - b.len() % 4) % 4;
                    self.buf.extend(std::iter::repeat_n(0u8, pad));
                }
                OscArg::Long(v) => self.buf.extend_from_slice(&v.to_be_bytes()),
                OscArg::Double(v) => self.buf.extend_from_slice(&v.to_bits().to_be_bytes()),
                OscArg::Time(v) => self.buf.extend_from_slice(&v.to_be_bytes()),
                OscArg::Char(v) | OscArg::Color(v) => self.buf.extend_from_slice(&v.to_be_bytes()),
                OscArg::Midi(m) => self.buf.extend_from_slice(&m),
                OscArg::Bool(_) | OscArg::Nil | OscArg::Inf => {}
            }
        }
        self.end_element();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The OSC 1.0 specification's own example: `/oscillator/4/frequency`
    /// with the float 440.0 is these 32 bytes (spec, "Examples").
    const SPEC_EXAMPLE: [u8; 32] = [
        0x2f, 0x6f, 0x73, 0x63, 0x69, 0x6c, 0x6c, 0x61, 0x74, 0x6f, 0x72, 0x2f, 0x34, 0x2f, 0x66,
        0x72, 0x65, 0x71, 0x75, 0x65, 0x6e, 0x63, 0x79, 0x00, 0x2c, 0x66, 0x00, 0x00, 0x43, 0xdc,
        0x00, 0x00,
    ];

    #[test]
    fn spec_example_decodes_and_encodes() {
        assert_eq!(
            OscWriter::message_len("/oscillator/4/frequency", &[OscArg::Float(440.0)]),
            32
        );
        let m = decode_messages(&SPEC_EXAMPLE).unwrap();
        assert_eq!(m.len(), 1);
        assert_eq!(m[0].address, "/oscillator/4/frequency");
        assert_eq!(m[0].args, vec![OscArg::Float(440.0)]);
        let mut w = OscWriter::new();
        w.message("/oscillator/4/frequency", &[OscArg::Float(440.0)]);
        assert_eq!(w.bytes(), &SPEC_EXAMPLE);
    }

    #[test]
    fn nested_bundles_round_trip_with_events_in_order() {
        let mut w = OscWriter::new();
        w.begin_bundle(TIME_IMMEDIATELY);
        w.message(
            "/a",
            &[OscArg::Int(-7), OscArg::Str("abcd"), OscArg::Bool(true)],
        );
        w.begin_bundle(42);
        w.message("/b", &[OscArg::Blob(&[1, 2, 3]), OscArg::Double(0.5)]);
        w.end_bundle();
        w.message("/c", &[]);
        w.end_bundle();
        let mut events = Vec::new();
        decode_packet(w.bytes(), |e| events.push(e)).unwrap();
        assert_eq!(events.len(), 7);
        assert_eq!(events[0], OscEvent::BundleStart { time: 1, depth: 1 });
        assert_eq!(events[2], OscEvent::BundleStart { time: 42, depth: 2 });
        assert_eq!(events[4], OscEvent::BundleEnd { depth: 2 });
        assert_eq!(events[6], OscEvent::BundleEnd { depth: 1 });
        let OscEvent::Message(b) = &events[3] else {
            panic!("{:?}", events[3])
        };
        assert_eq!(b.args, vec![OscArg::Blob(&[1, 2, 3]), OscArg::Double(0.5)]);
        let OscEvent::Message(a) = &events[1] else {
            panic!()
        };
        assert_eq!(a.args[1], OscArg::Str("abcd"));
    }

    #[test]
    fn malformed_packets_name_the_offset() {
        // Truncated float: the address and tag are fine, 2 of 4 bytes follow.
        let e = decode_messages(&SPEC_EXAMPLE[..30]).unwrap_err();
        assert!(e.to_string().contains("multiple of 4"), "{e}");
        let mut bad = SPEC_EXAMPLE.to_vec();
        bad.truncate(28);
        bad.extend_from_slice(&[0x43, 0xdc, 0, 0, 0, 0, 0, 0]);
        let e = decode_messages(&bad).unwrap_err();
        assert!(e.to_string().contains("after its arguments"), "{e}");
        let e = decode_messages(b"abc\0").unwrap_err();
        assert!(e.to_string().contains("does not start with '/'"), "{e}");
        // A bundle element claiming 8 bytes where 4 remain (the size field ends at byte 20).
        let e = decode_messages(b"#bundle\0\0\0\0\0\0\0\0\x01\0\0\0\x08/ab\0").unwrap_err();
        assert!(e.to_string().contains("byte 20"), "{e}");
        let e = decode_messages(b"/a\0\0,[]\0").unwrap_err();
        assert_eq!(e.kind, crate::ErrorKind::Unsupported);
    }

    #[test]
    fn deep_nesting_is_refused() {
        let mut w = OscWriter::new();
        for _ in 0..MAX_BUNDLE_DEPTH + 1 {
            w.begin_bundle(1);
        }
        w.message("/x", &[]);
        for _ in 0..MAX_BUNDLE_DEPTH + 1 {
            w.end_bundle();
        }
        let e = decode_messages(w.bytes()).unwrap_err();
        assert!(e.to_string().contains("nested deeper"), "{e}");
    }
}
