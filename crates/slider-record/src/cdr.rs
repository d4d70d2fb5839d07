//! OMG CDR (XCDR1, as ROS 2's rmw layers write it) for the messages of [`crate::ros`]:
//! the project's own encoder and decoder.
//!
//! A serialized message is a 4-byte encapsulation header (`00 01 00 00` little-endian,
//! `00 00 00 00` big-endian; the writer always writes little-endian) and the body. In the
//! body each primitive is aligned to its own size (`u32` to 4, `f64` to 8) counted from
//! the first byte after the header; padding bytes are zero. A string is a `u32` length
//! that includes the terminating NUL, the bytes, the NUL; a sequence is a `u32` element
//! count and the elements; a fixed array (`float64[36]`) is its elements without a count.
//! Limits: no optional members, no XCDR2, no wide strings (no message here has them).

/// What is wrong with the bytes of one message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// The message is shorter than the encapsulation header.
    #[error("{len} bytes are too short for the 4-byte CDR encapsulation header")]
    NoHeader {
        /// The message's length (bytes).
        len: usize,
    },
    /// The encapsulation is not plain CDR.
    #[error("encapsulation {kind:#06x} is not plain CDR (0x0000 big- or 0x0001 little-endian)")]
    Encapsulation {
        /// The header's first two bytes, big-endian.
        kind: u16,
    },
    /// The body ends before a field does.
    #[error("truncated: {need} more byte(s) needed at body offset {at}, {left} left")]
    Truncated {
        /// Offset in the body (bytes after the header).
        at: usize,
        /// Bytes needed there, padding included.
        need: usize,
        /// Bytes left.
        left: usize,
    },
    /// A string is not NUL-terminated UTF-8.
    #[error("string at body offset {at}: {problem}")]
    BadString {
        /// Offset of the string's length in the body.
        at: usize,
        /// `no terminating NUL` or `not UTF-8`.
        problem: &'static str,
    },
    /// A sequence's count cannot fit in the bytes that are left.
    #[error("sequence at body offset {at}: {count} elements cannot fit in the {left} bytes left")]
    SequenceTooLong {
        /// Offset in the body after the count.
        at: usize,
        /// The element count read.
        count: u32,
        /// Bytes left.
        left: usize,
    },
}

/// Writes the body of a little-endian CDR message after its encapsulation header.
#[derive(Debug, Default)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl CdrWriter {
    /// A writer holding the little-endian encapsulation header.
    pub fn new() -> Self {
        CdrWriter {
            buf: vec![0x00, 0x01, 0x00, 0x00],
        }
    }

    /// Pads with zeros to a multiple of `n` counted from the end of the header.
    fn align(&mut self, n: usize) {
        while !(self.buf.len() - 4).is_multiple_of(n) {
            self.buf.push(0);
        }
    }

    /// A `uint8`/`bool`/`char` byte (no alignment).
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    /// A `uint32`, aligned to 4.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// An `int32`, aligned to 4.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A `float32`, aligned to 4.
    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A `float64`, aligned to 8.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// `u32` length including the NUL, the bytes, the NUL.
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    /// A sequence count.
    pub fn count(&mut self, n: usize) {
        self.u32(n as u32);
    }
    /// A `uint8[]` sequence: its count, then the bytes.
    pub fn bytes(&mut self, b: &[u8]) {
        self.count(b.len());
        self.buf.extend_from_slice(b);
    }
    /// The whole message, header included.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// Reads a CDR message (either byte order) field by field.
#[derive(Debug)]
pub struct CdrReader<'a> {
    body: &'a [u8],
    pos: usize,
    little: bool,
}

impl<'a> CdrReader<'a> {
    /// Checks the encapsulation header.
    pub fn new(data: &'a [u8]) -> Result<Self, CdrError> {
        if data.len() < 4 {
            return Err(CdrError::NoHeader { len: data.len() });
        }
        let kind = u16::from_be_bytes([data[0], data[1]]);
        let little = match kind {
            0x0001 => true,
            0x0000 => false,
            _ => return Err(CdrError::Encapsulation { kind }),
        };
        Ok(CdrReader {
            body: &data[4..],
            pos: 0,
            little,
        })
    }

    fn left(&self) -> usize {
        self.body.len() - self.pos
    }

    fn take(&mut self, n: usize, align: usize) -> Result<&'a [u8], CdrError> {
        let pad = (align - self.pos % align) % align;
        if self.left() < pad + n {
            return Err(CdrError::Truncated {
                at: self.pos,
                need: pad + n,
                left: self.left(),
            });
        }
        self.pos += pad;
        let s = &self.body[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn arr<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        let s = self.take(N, N)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        if !self.little {
            a.reverse();
        }
        Ok(a)
    }

    /// A byte; fails when the body has ended.
    pub fn u8(&mut self) -> Result<u8, CdrError> {
        Ok(self.take(1, 1)?[0])
    }
    /// A `uint32`, after its alignment padding; fails when truncated.
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        self.arr::<4>().map(u32::from_le_bytes)
    }
    /// An `int32`, after its alignment padding; fails when truncated.
    pub fn i32(&mut self) -> Result<i32, CdrError> {
        self.arr::<4>().map(i32::from_le_bytes)
    }
    /// A `float32`, after its alignment padding; fails when truncated.
    pub fn f32(&mut self) -> Result<f32, CdrError> {
        self.arr::<4>().map(f32::from_le_bytes)
    }
    /// A `float64`, after its alignment padding; fails when truncated.
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        self.arr::<8>().map(f64::from_le_bytes)
    }
    /// A string (length 0 without a NUL is accepted as empty); fails when truncated,
    /// without its NUL or not UTF-8.
    pub fn string(&mut self) -> Result<String, CdrError> {
        let len = self.u32()? as usize;
        let at = self.pos;
        if len == 0 {
            // some writers send an empty string as length 0, without the NUL
            return Ok(String::new());
        }
        if len > self.left() {
            return Err(CdrError::Truncated {
                at,
                need: len,
                left: self.left(),
            });
        }
        let b = self.take(len, 1)?;
        let (text, nul) = b.split_at(len - 1);
        if nul != [0] {
            return Err(CdrError::BadString {
                at,
                problem: "no terminating NUL",
            });
        }
        String::from_utf8(text.to_vec()).map_err(|_| CdrError::BadString {
            at,
            problem: "not UTF-8",
        })
    }
    /// A sequence count, refused when `count * min_size` bytes cannot follow.
    pub fn count(&mut self, min_size: usize) -> Result<usize, CdrError> {
        let count = self.u32()?;
        let at = self.pos;
        if (count as usize).saturating_mul(min_size.max(1)) > self.left() {
            return Err(CdrError::SequenceTooLong {
                at,
                count,
                left: self.left(),
            });
        }
        Ok(count as usize)
    }
    /// A `uint8[]` sequence; fails when its count exceeds the bytes left.
    pub fn bytes(&mut self) -> Result<Vec<u8>, CdrError> {
        let n = self.count(1)?;
        Ok(self.take(n, 1)?.to_vec())
    }
}

/// A message type with a CDR form.
pub trait Cdr: Sized {
    /// Appends the message's fields to `w`.
    fn write(&self, w: &mut CdrWriter);
    /// Reads the message's fields from `r`; fails on truncated or malformed bytes.
    fn read(r: &mut CdrReader) -> Result<Self, CdrError>;

    /// The whole serialized message, header included.
    fn to_cdr(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.write(&mut w);
        w.finish()
    }

    /// Decodes a whole serialized message (bytes after the message are ignored, as the
    /// rmw layers pad to 4).
    fn from_cdr(data: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(data)?;
        Self::read(&mut r)
    }
}
