//! The seeded mutator: byte and text mutations of valid files, and forestcl containers
//! mutated inside a resealed header length and checksum.

use forestcl::random::SplitMix64;

/// Values a number in a text file is swapped for.
const HOSTILE: &[&str] = &[
    "1e39",
    "-1e39",
    "1e308",
    "-1",
    "0",
    "-0",
    "nan",
    "inf",
    "4294967295",
    "18446744073709551615",
    "99999999999999999999",
    "2147483648",
    "1e-45",
    "0x10",
    "",
    "1.5",
    "65536",
    "1000000",
];

pub struct Mutator(pub SplitMix64);

impl Mutator {
    pub fn below(&mut self, n: usize) -> usize {
        (self.0.next_u64() % n.max(1) as u64) as usize
    }

    fn range(&mut self, len: usize) -> (usize, usize) {
        let a = self.below(len + 1);
        let b = a + self.below((len - a).min(64) + 1);
        (a, b)
    }

    /// One to four stacked mutations of `input`, splicing from `pool` at times.
    pub fn bytes(&mut self, input: &[u8], pool: &[Vec<u8>], text: bool) -> Vec<u8> {
        let mut v = input.to_vec();
        for _ in 0..1 + self.below(4) {
            let len = v.len();
            match self.below(if text { 9 } else { 7 }) {
                0 if len > 0 => {
                    let i = self.below(len);
                    v[i] ^= 1 << self.below(8);
                }
                1 if len > 0 => {
                    let i = self.below(len);
                    v[i] = self.0.next_u64() as u8;
                }
                2 => v.truncate(self.below(len + 1)),
                3 => {
                    let (a, b) = self.range(len);
                    v.drain(a..b);
                }
                4 => {
                    // A block repeated, up to a few thousand times.
                    let (a, b) = self.range(len);
                    let block = v[a..b].to_vec();
                    let times = [1, 2, 10, 1000, 5000][self.below(5)];
                    let at = self.below(v.len() + 1);
                    let rep: Vec<u8> = block
                        .iter()
                        .copied()
                        .cycle()
                        .take(block.len() * times)
                        .collect();
                    v.splice(at..at, rep);
                }
                5 => {
                    let other = &pool[self.below(pool.len())];
                    let (a, b) = self.range(other.len());
                    let at = self.below(len + 1);
                    let end = (at + self.below(64)).min(len);
                    v.splice(at..end, other[a..b].iter().copied());
                }
                6 if len > 0 => {
                    // Bytes that are special to parsers.
                    let i = self.below(len);
                    v[i] = [0u8, 0xFF, b'\n', b'"', b'[', b'=', b',', b'/', b'-', 0x80]
                        [self.below(10)];
                }
                _ => self.number(&mut v),
            }
        }
        v
    }

    /// A number in the text swapped for a hostile one.
    fn number(&mut self, v: &mut Vec<u8>) {
        let starts: Vec<usize> = (0..v.len())
            .filter(|&i| v[i].is_ascii_digit() && (i == 0 || !v[i - 1].is_ascii_alphanumeric()))
            .collect();
        if starts.is_empty() {
            return;
        }
        let a = starts[self.below(starts.len())];
        let mut b = a;
        while b < v.len()
            && (v[b].is_ascii_alphanumeric() || v[b] == b'.' || v[b] == b'-' || v[b] == b'+')
        {
            b += 1;
        }
        let h = HOSTILE[self.below(HOSTILE.len())];
        v.splice(a..b, h.bytes());
    }

    /// A container mutated: raw (the checksum mostly refuses it), or its header or payload
    /// mutated and the container resealed.
    pub fn container(&mut self, input: &[u8], pool: &[Vec<u8>]) -> Vec<u8> {
        let parts = (input.len() >= 24).then(|| {
            let hlen = u32::from_le_bytes(input[12..16].try_into().unwrap()) as usize;
            (16 + hlen <= input.len() - 8).then_some(hlen)
        });
        let Some(Some(hlen)) = parts else {
            return self.bytes(input, pool, false);
        };
        let (json, payload) = (&input[16..16 + hlen], &input[16 + hlen..input.len() - 8]);
        let (json, payload) = match self.below(10) {
            0..=2 => return self.bytes(input, pool, false),
            3..=7 => (self.bytes(json, &[json.to_vec()], true), payload.to_vec()),
            _ => {
                let mut p = payload.to_vec();
                if p.len() >= 4 && self.below(2) == 0 {
                    // A float made non-finite or huge.
                    let i = 4 * self.below(p.len() / 4);
                    let f = [f32::NAN, f32::INFINITY, -1.0, 3e38][self.below(4)];
                    p[i..i + 4].copy_from_slice(&f.to_le_bytes());
                } else {
                    p = self.bytes(&p, &[payload.to_vec()], false);
                }
                (json.to_vec(), p)
            }
        };
        let mut out = input[..12].to_vec();
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(&json);
        out.extend_from_slice(&payload);
        let sum = xxhash_rust::xxh3::xxh3_64(&out);
        out.extend_from_slice(&sum.to_le_bytes());
        out
    }
}
