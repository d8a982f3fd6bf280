//! CDR (XCDR1, little endian, with the 4-byte encapsulation header
//! `00 01 00 00`), as Fast-CDR writes it for rmw_zenoh and rosbag2: every
//! primitive aligned to its size counted from the byte after the header;
//! strings as a `u32` length that includes the NUL, the bytes and the NUL;
//! sequences as a `u32` count and the elements; fixed arrays without a count.
//!
//! Decoding never panics and never allocates more than the input can hold:
//! every length is checked against the bytes left.

use crate::error::CdrError;

/// The encapsulation header of CDR little endian.
pub const HEADER_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Writes one CDR payload.
#[derive(Debug, Clone)]
pub struct Writer {
    buf: Vec<u8>,
}

impl Default for Writer {
    fn default() -> Self {
        Self::new()
    }
}

/// Writer methods for fixed-size little-endian primitives, aligned to their size (CDR).
macro_rules! put_le {
    ($($(#[$doc:meta])* $name:ident: $t:ty,)*) => {$(
        $(#[$doc])*
        pub fn $name(&mut self, v: $t) {
            self.align(core::mem::size_of::<$t>());
            self.buf.extend_from_slice(&v.to_le_bytes());
        }
    )*};
}

impl Writer {
    /// A payload that starts with [`HEADER_LE`].
    pub fn new() -> Self {
        let mut buf = Vec::with_capacity(256);
        buf.extend_from_slice(&HEADER_LE);
        Writer { buf }
    }

    fn align(&mut self, n: usize) {
        let pos = self.buf.len() - 4;
        let pad = (n - pos % n) % n;
        self.buf.extend(std::iter::repeat_n(0u8, pad));
    }

    /// `uint8` / `byte` / `char`.
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    /// `bool`.
    pub fn bool(&mut self, v: bool) {
        self.buf.push(v as u8);
    }
    put_le! {
        /// `uint16`.
        u16: u16,
        /// `int32`.
        i32: i32,
        /// `uint32`.
        u32: u32,
        /// `int64`.
        i64: i64,
        /// `uint64`.
        u64: u64,
        /// `float64`.
        f64: f64,
    }
    /// A sequence length or string length (`u32`). Lengths beyond `u32` are
    /// not representable in CDR; the messages of this crate never build them.
    pub fn len(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }
    /// `string`.
    pub fn string(&mut self, s: &str) {
        self.len(s.len() + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    /// `float64[]`.
    pub fn f64_seq(&mut self, v: &[f64]) {
        self.len(v.len());
        for x in v {
            self.f64(*x);
        }
    }
    /// `float64[N]`.
    pub fn f64_array(&mut self, v: &[f64]) {
        for x in v {
            self.f64(*x);
        }
    }
    /// `uint16[]`.
    pub fn u16_seq(&mut self, v: &[u16]) {
        self.len(v.len());
        for x in v {
            self.u16(*x);
        }
    }
    /// `string[]`.
    pub fn string_seq(&mut self, v: &[String]) {
        self.len(v.len());
        for s in v {
            self.string(s);
        }
    }
    /// The finished payload.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// Reads one CDR payload.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    /// Check the encapsulation header and read from after it.
    pub fn new(payload: &'a [u8]) -> Result<Self, CdrError> {
        if payload.len() < 4 {
            return Err(CdrError::NoHeader(payload.len()));
        }
        if payload[0] != 0 || payload[1] != 1 {
            return Err(CdrError::Encapsulation(payload[0], payload[1]));
        }
        Ok(Reader { data: &payload[4..], pos: 0 })
    }

    /// Bytes not yet read.
    pub fn remaining(&self) -> usize {
        self.data.len() - self.pos
    }

    fn take(&mut self, field: &'static str, align: usize, n: usize) -> Result<&'a [u8], CdrError> {
        let pad = (align - self.pos % align) % align;
        let start = self.pos.checked_add(pad).filter(|s| *s <= self.data.len()).ok_or(CdrError::Truncated {
            field,
            offset: self.pos,
            needed: pad + n,
            available: self.remaining(),
        })?;
        let end = start.checked_add(n).filter(|e| *e <= self.data.len()).ok_or(CdrError::Truncated {
            field,
            offset: self.pos,
            needed: pad + n,
            available: self.remaining(),
        })?;
        self.pos = end;
        Ok(&self.data[start..end])
    }

    /// `uint8`.
    pub fn u8(&mut self, field: &'static str) -> Result<u8, CdrError> {
        Ok(self.take(field, 1, 1)?[0])
    }
    /// `uint16`.
    pub fn u16(&mut self, field: &'static str) -> Result<u16, CdrError> {
        let b = self.take(field, 2, 2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }
    /// `int32`.
    pub fn i32(&mut self, field: &'static str) -> Result<i32, CdrError> {
        let b = self.take(field, 4, 4)?;
        Ok(i32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    /// `uint32`.
    pub fn u32(&mut self, field: &'static str) -> Result<u32, CdrError> {
        let b = self.take(field, 4, 4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    /// `int64`.
    pub fn i64(&mut self, field: &'static str) -> Result<i64, CdrError> {
        let b = self.take(field, 8, 8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(i64::from_le_bytes(a))
    }
    /// `uint64`.
    pub fn u64(&mut self, field: &'static str) -> Result<u64, CdrError> {
        let b = self.take(field, 8, 8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }
    /// `float64`.
    pub fn f64(&mut self, field: &'static str) -> Result<f64, CdrError> {
        let b = self.take(field, 8, 8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(f64::from_le_bytes(a))
    }
    /// A sequence count, checked against the bytes left (each element takes
    /// at least `min_elem` bytes).
    pub fn count(&mut self, field: &'static str, min_elem: usize) -> Result<usize, CdrError> {
        let count = self.u32(field)?;
        let need = (count as usize).saturating_mul(min_elem.max(1));
        if need > self.remaining() {
            return Err(CdrError::SequenceTooLong { field, count, available: self.remaining() });
        }
        Ok(count as usize)
    }
    /// `string`.
    pub fn string(&mut self, field: &'static str) -> Result<String, CdrError> {
        let offset = self.pos;
        let len = self.u32(field)?;
        if len == 0 {
            return Err(CdrError::BadString { field, offset, len });
        }
        let b = self.take(field, 1, len as usize)?;
        let (text, nul) = b.split_at(b.len() - 1);
        if nul != [0] || text.contains(&0) {
            return Err(CdrError::BadString { field, offset, len });
        }
        String::from_utf8(text.to_vec()).map_err(|_| CdrError::NotUtf8 { field })
    }
    /// `float64[]`.
    pub fn f64_seq(&mut self, field: &'static str) -> Result<Vec<f64>, CdrError> {
        let n = self.count(field, 8)?;
        (0..n).map(|_| self.f64(field)).collect()
    }
    /// `float64[N]`.
    pub fn f64_array<const N: usize>(&mut self, field: &'static str) -> Result<[f64; N], CdrError> {
        let mut a = [0.0; N];
        for x in a.iter_mut() {
            *x = self.f64(field)?;
        }
        Ok(a)
    }
    /// `uint16[]`.
    pub fn u16_seq(&mut self, field: &'static str) -> Result<Vec<u16>, CdrError> {
        let n = self.count(field, 2)?;
        (0..n).map(|_| self.u16(field)).collect()
    }
    /// `string[]`.
    pub fn string_seq(&mut self, field: &'static str) -> Result<Vec<String>, CdrError> {
        let n = self.count(field, 5)?;
        (0..n).map(|_| self.string(field)).collect()
    }
    /// The end of the message: at most 3 bytes of zero padding may follow
    /// (DDS pads payloads to a multiple of 4).
    pub fn finish(self) -> Result<(), CdrError> {
        let rest = &self.data[self.pos..];
        if rest.len() > 3 || rest.iter().any(|b| *b != 0) {
            return Err(CdrError::Trailing(rest.len()));
        }
        Ok(())
    }
}

/// A message or service payload with a CDR form and a ROS type name.
pub trait Message: Sized {
    /// `pkg/msg/Name` (or `pkg/srv/Name_Request` / `_Response`).
    const TYPE_NAME: &'static str;
    /// Append the fields.
    fn write(&self, w: &mut Writer);
    /// Read the fields.
    fn read(r: &mut Reader<'_>) -> Result<Self, CdrError>;

    /// The full CDR payload, header included.
    fn to_cdr(&self) -> Vec<u8> {
        let mut w = Writer::new();
        self.write(&mut w);
        w.finish()
    }

    /// Decode a full CDR payload, header included; trailing data is an error.
    fn from_cdr(payload: &[u8]) -> Result<Self, CdrError> {
        let mut r = Reader::new(payload)?;
        let m = Self::read(&mut r)?;
        r.finish()?;
        Ok(m)
    }
}
