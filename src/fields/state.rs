//! Raw little-endian state streams for checkpoints: every writer has a reader that
//! takes the values back in the same order, bit for bit.

/// Appends values to a byte buffer.
#[derive(Debug, Default)]
pub struct StateWriter {
    pub buf: Vec<u8>,
}

impl StateWriter {
    pub fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f64(&mut self, v: f64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A length-prefixed slice.
    pub fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        for x in v {
            self.f64(*x);
        }
    }

    pub fn u64s(&mut self, v: &[u64]) {
        self.u64(v.len() as u64);
        for x in v {
            self.u64(*x);
        }
    }

    pub fn u32s(&mut self, v: &[u32]) {
        self.u64(v.len() as u64);
        for x in v {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }
}

/// Reads back what a [`StateWriter`] wrote.
#[derive(Debug)]
pub struct StateReader<'a> {
    buf: &'a [u8],
    pos: usize,
}

/// A checkpoint whose payload does not match what the model expects.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("the checkpoint does not fit this case: {0}")]
pub struct StateError(pub String);

impl<'a> StateReader<'a> {
    pub fn new(buf: &'a [u8]) -> Self {
        StateReader { buf, pos: 0 }
    }

    /// The next `count` values of `size` bytes; a count past the end (however large) is
    /// an error, not an overflow.
    fn take_values(&mut self, count: u64, size: usize) -> Result<&'a [u8], StateError> {
        let n = usize::try_from(count)
            .ok()
            .and_then(|c| c.checked_mul(size))
            .ok_or_else(|| StateError("it ends early".into()))?;
        self.take(n)
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], StateError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.buf.len())
            .ok_or_else(|| StateError("it ends early".into()))?;
        let s = &self.buf[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    pub fn u64(&mut self) -> Result<u64, StateError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }

    pub fn f64(&mut self) -> Result<f64, StateError> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }

    /// A length-prefixed slice into `out`; with `expect`, its length must be that.
    pub fn f64s(
        &mut self,
        out: &mut Vec<f64>,
        expect: Option<usize>,
        what: &str,
    ) -> Result<(), StateError> {
        let n = self.u64()?;
        if let Some(e) = expect
            && e as u64 != n
        {
            return Err(StateError(format!("{what} has {n} values, the case {e}")));
        }
        let raw = self.take_values(n, 8)?;
        out.clear();
        out.extend(
            raw.chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap())),
        );
        Ok(())
    }

    pub fn u64s(&mut self, out: &mut Vec<u64>) -> Result<(), StateError> {
        let n = self.u64()?;
        let raw = self.take_values(n, 8)?;
        out.clear();
        out.extend(
            raw.chunks_exact(8)
                .map(|c| u64::from_le_bytes(c.try_into().unwrap())),
        );
        Ok(())
    }

    pub fn u32s(&mut self, out: &mut Vec<u32>) -> Result<(), StateError> {
        let n = self.u64()?;
        let raw = self.take_values(n, 4)?;
        out.clear();
        out.extend(
            raw.chunks_exact(4)
                .map(|c| u32::from_le_bytes(c.try_into().unwrap())),
        );
        Ok(())
    }

    /// True when everything was read.
    pub fn finished(&self) -> bool {
        self.pos == self.buf.len()
    }
}
