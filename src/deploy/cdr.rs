//! OMG CDR (the DDS wire encoding, XCDR version 1 and 2 plain) for the fixed-size structs the Go2 speaks,
//! converted to and from their C layout. Unitree's robot computes each message's CRC over the C struct, so
//! lure builds the C struct (`go2.rs`) and encodes it field by field; the two layouts differ in padding
//! only (CDR aligns each primitive to its size from the start of the payload, the C struct also pads a
//! nested struct to its own alignment). Little-endian throughout, as the robot sends.
//!
//! The variable-size RPC messages (the motion switcher's request and response) use [`Writer`] and
//! [`Reader`] directly.

/// A field of a fixed-size IDL struct.
#[derive(Debug, Clone, Copy)]
pub enum Field {
    /// `count` primitives of `size` bytes (1, 2, 4 or 8).
    Prim { size: usize, count: usize },
    /// `count` nested structs.
    Struct { fields: &'static [Field], count: usize },
}

/// Shorthands for the descriptors.
pub const fn u8s(count: usize) -> Field {
    Field::Prim { size: 1, count }
}
pub const fn u16s(count: usize) -> Field {
    Field::Prim { size: 2, count }
}
pub const fn u32s(count: usize) -> Field {
    Field::Prim { size: 4, count }
}

/// Which CDR: version 1 aligns 8-byte primitives to 8, version 2 to 4.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Version {
    Xcdr1,
    Xcdr2,
}

impl Version {
    fn align(self, size: usize) -> usize {
        match self {
            Version::Xcdr1 => size,
            Version::Xcdr2 => size.min(4),
        }
    }
}

/// A payload that ended before its struct did.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("CDR payload: {found} bytes, the struct needs at least {needed}")]
pub struct Truncated {
    pub found: usize,
    pub needed: usize,
}

fn up(at: usize, align: usize) -> usize {
    at.div_ceil(align) * align
}

fn c_align(fields: &[Field]) -> usize {
    fields
        .iter()
        .map(|f| match f {
            Field::Prim { size, .. } => *size,
            Field::Struct { fields, .. } => c_align(fields),
        })
        .max()
        .unwrap_or(1)
}

/// The C struct's size (with its trailing padding), bytes.
pub fn c_size(fields: &[Field]) -> usize {
    let mut at = 0;
    walk(fields, &mut at, &mut 0, Version::Xcdr1, &mut |_, _, _| {});
    up(at, c_align(fields))
}

/// Visits every primitive with its C offset and CDR offset.
fn walk(fields: &[Field], c: &mut usize, cdr: &mut usize, v: Version, f: &mut dyn FnMut(usize, usize, usize)) {
    for field in fields {
        match *field {
            Field::Prim { size, count } => {
                for _ in 0..count {
                    *c = up(*c, size);
                    *cdr = up(*cdr, v.align(size));
                    f(*c, *cdr, size);
                    *c += size;
                    *cdr += size;
                }
            }
            Field::Struct { fields, count } => {
                let align = c_align(fields);
                for _ in 0..count {
                    *c = up(*c, align);
                    walk(fields, c, cdr, v, f);
                    *c = up(*c, align);
                }
            }
        }
    }
}

/// The CDR payload (without the 4-byte encapsulation header) of a C struct.
pub fn c_to_cdr(fields: &[Field], c_bytes: &[u8], v: Version) -> Vec<u8> {
    debug_assert_eq!(c_bytes.len(), c_size(fields));
    let mut out = Vec::with_capacity(c_bytes.len());
    walk(fields, &mut 0, &mut 0, v, &mut |c, cdr, size| {
        out.resize(cdr, 0);
        out.extend_from_slice(&c_bytes[c..c + size]);
    });
    out
}

/// The C struct of a CDR payload; its padding zero. Bytes past the struct are ignored (a writer may pad
/// the payload to 4).
pub fn cdr_to_c(fields: &[Field], payload: &[u8], v: Version) -> Result<Vec<u8>, Truncated> {
    let mut out = vec![0u8; c_size(fields)];
    let mut needed = 0;
    walk(fields, &mut 0, &mut 0, v, &mut |c, cdr, size| {
        needed = cdr + size;
        if needed <= payload.len() {
            out[c..c + size].copy_from_slice(&payload[cdr..cdr + size]);
        }
    });
    if needed > payload.len() {
        return Err(Truncated { found: payload.len(), needed });
    }
    Ok(out)
}

/// A CDR encoder for variable-size messages (little-endian).
#[derive(Debug, Default)]
pub struct Writer {
    pub buf: Vec<u8>,
}

impl Writer {
    fn align(&mut self, n: usize) {
        self.buf.resize(up(self.buf.len(), n), 0);
    }
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub fn bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// An 8-byte integer (XCDR1: aligned to 8).
    pub fn i64(&mut self, v: i64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A string: its length with the terminating NUL, the bytes, the NUL.
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    /// A sequence of octets.
    pub fn bytes(&mut self, b: &[u8]) {
        self.u32(b.len() as u32);
        self.buf.extend_from_slice(b);
    }
}

/// Why a variable-size message did not decode.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecodeError {
    #[error("CDR payload ends at byte {0}, inside a field")]
    Truncated(usize),
    #[error("CDR string at byte {0}: not NUL-terminated UTF-8")]
    BadString(usize),
}

/// A CDR decoder for variable-size messages (little-endian, XCDR1 alignment).
pub struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Self { data, pos: 0 }
    }
    fn take(&mut self, align: usize, n: usize) -> Result<&'a [u8], DecodeError> {
        let at = up(self.pos, align);
        let end = at.checked_add(n).filter(|e| *e <= self.data.len()).ok_or(DecodeError::Truncated(self.data.len()))?;
        self.pos = end;
        Ok(&self.data[at..end])
    }
    pub fn u8(&mut self) -> Result<u8, DecodeError> {
        Ok(self.take(1, 1)?[0])
    }
    pub fn bool(&mut self) -> Result<bool, DecodeError> {
        Ok(self.u8()? != 0)
    }
    pub fn i32(&mut self) -> Result<i32, DecodeError> {
        let b = self.take(4, 4)?;
        Ok(i32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    pub fn u32(&mut self) -> Result<u32, DecodeError> {
        let b = self.take(4, 4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    pub fn i64(&mut self) -> Result<i64, DecodeError> {
        let b = self.take(8, 8)?;
        Ok(i64::from_le_bytes(std::array::from_fn(|k| b[k])))
    }
    pub fn string(&mut self) -> Result<String, DecodeError> {
        let at = self.pos;
        let n = self.u32()? as usize;
        let b = self.take(1, n)?;
        match b.split_last() {
            Some((0, s)) => std::str::from_utf8(s).map(str::to_owned).map_err(|_| DecodeError::BadString(at)),
            _ => Err(DecodeError::BadString(at)),
        }
    }
    pub fn bytes(&mut self) -> Result<Vec<u8>, DecodeError> {
        let n = self.u32()? as usize;
        Ok(self.take(1, n)?.to_vec())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const INNER: &[Field] = &[u8s(1), u32s(1), u8s(1)];
    const OUTER: &[Field] = &[u16s(1), Field::Struct { fields: INNER, count: 2 }, u8s(1)];

    #[test]
    fn c_and_cdr_layouts_differ_only_in_padding() {
        // C: u16 @0, inner[0] {u8 @4, u32 @8, u8 @12} (size 12, aligned 4), inner[1] @16..28, u8 @28 -> 32.
        assert_eq!(c_size(OUTER), 32);
        let mut c = vec![0u8; 32];
        c[0..2].copy_from_slice(&0x0102u16.to_le_bytes());
        c[4] = 7;
        c[8..12].copy_from_slice(&0xAABBCCDDu32.to_le_bytes());
        c[12] = 9;
        c[16] = 11;
        c[20..24].copy_from_slice(&5u32.to_le_bytes());
        c[24] = 13;
        c[28] = 15;
        // CDR: u16 @0, u8 @2, u32 @4, u8 @8, u8 @9, u32 @12, u8 @16, u8 @17.
        let cdr = c_to_cdr(OUTER, &c, Version::Xcdr1);
        assert_eq!(cdr.len(), 18);
        assert_eq!((cdr[2], cdr[8], cdr[9], cdr[16], cdr[17]), (7, 9, 11, 13, 15));
        assert_eq!(&cdr[4..8], &0xAABBCCDDu32.to_le_bytes());
        assert_eq!(cdr_to_c(OUTER, &cdr, Version::Xcdr1).unwrap(), c);
        assert_eq!(cdr_to_c(OUTER, &cdr[..17], Version::Xcdr1), Err(Truncated { found: 17, needed: 18 }));
    }

    #[test]
    fn strings_sequences_and_eight_byte_alignment_round_trip() {
        let mut w = Writer::default();
        w.u8(1);
        w.i64(-5);
        w.string("normal");
        w.bytes(&[1, 2]);
        w.bool(true);
        assert_eq!(w.buf.len(), 8 + 8 + 4 + 7 + 1 + 4 + 2 + 1);
        let mut r = Reader::new(&w.buf);
        assert_eq!(r.u8().unwrap(), 1);
        assert_eq!(r.i64().unwrap(), -5);
        assert_eq!(r.string().unwrap(), "normal");
        assert_eq!(r.bytes().unwrap(), vec![1, 2]);
        assert!(r.bool().unwrap());
        assert!(r.u8().is_err());
        // A length past the end is an error, not a panic.
        let mut bad = Writer::default();
        bad.u32(1 << 30);
        assert!(Reader::new(&bad.buf).string().is_err());
    }
}
