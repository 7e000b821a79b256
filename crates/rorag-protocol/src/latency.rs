//! A fixed-size, allocation-free latency histogram: the quantiles of the
//! daemon's `DaemonStatus` and of the damper bridge's `DamperBridgeStatus`.
//!
//! Log-linear buckets: values below 64 ns are exact; above, each power of
//! two is split into 32 buckets, so a reported percentile is at most 1/32
//! (3.1 %) above the true value. Range up to 2^40 ns (18 minutes);
//! larger values land in the last bucket. `record` is O(1), no allocation.

const SUB_BITS: u32 = 5;
const SUB: usize = 1 << SUB_BITS;
const MAX_EXP: usize = 40;
const BUCKETS: usize = 64 + (MAX_EXP - 6) * SUB;

/// Latency histogram, ns.
#[derive(Clone)]
pub struct Histogram {
    counts: [u64; BUCKETS],
    total: u64,
    max: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self {
            counts: [0; BUCKETS],
            total: 0,
            max: 0,
        }
    }
}

impl core::fmt::Debug for Histogram {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Histogram")
            .field("total", &self.total)
            .field("max", &self.max)
            .finish()
    }
}

fn index(v: u64) -> usize {
    if v < 64 {
        return v as usize;
    }
    let exp = 63 - v.leading_zeros() as usize; // >= 6
    if exp >= MAX_EXP {
        return BUCKETS - 1;
    }
    let sub = ((v >> (exp as u32 - SUB_BITS)) as usize) & (SUB - 1);
    64 + (exp - 6) * SUB + sub
}

/// Upper edge of bucket `i` (the value reported for it).
fn upper(i: usize) -> u64 {
    if i < 64 {
        return i as u64;
    }
    let exp = (i - 64) / SUB + 6;
    let sub = ((i - 64) % SUB) as u64;
    let step = 1u64 << (exp as u32 - SUB_BITS);
    (1u64 << exp) + (sub + 1) * step - 1
}

impl Histogram {
    /// Adds one value.
    #[inline]
    pub fn record(&mut self, v_ns: u64) {
        self.counts[index(v_ns)] += 1;
        self.total += 1;
        if v_ns > self.max {
            self.max = v_ns;
        }
    }

    /// Number of values.
    pub fn count(&self) -> u64 {
        self.total
    }

    /// Largest value, exact.
    pub fn max(&self) -> u64 {
        self.max
    }

    /// The `q`-quantile (0..=1), as the upper edge of its bucket (capped at
    /// the maximum); 0 when empty.
    pub fn quantile(&self, q: f64) -> u64 {
        if self.total == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.total as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (i, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return upper(i).min(self.max);
            }
        }
        self.max
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_are_monotonic_and_tight() {
        let mut last = 0;
        for v in (0..200_000u64).chain([1 << 30, 1 << 39, u64::MAX]) {
            let i = index(v);
            assert!(i >= last || v > 200_000, "index not monotonic at {v}");
            last = i;
            assert!(
                upper(i) >= v || i == BUCKETS - 1,
                "value {v} above its bucket edge {}",
                upper(i)
            );
            if v >= 64 && i < BUCKETS - 1 {
                assert!(
                    (upper(i) - v) as f64 <= v as f64 / 32.0,
                    "bucket too wide at {v}"
                );
            }
        }
    }

    #[test]
    fn quantiles_of_a_known_set() {
        let mut h = Histogram::default();
        for v in 1..=1000u64 {
            h.record(v * 1000);
        }
        assert_eq!(h.count(), 1000);
        assert_eq!(h.max(), 1_000_000);
        let p50 = h.quantile(0.5);
        assert!((500_000..=516_000).contains(&p50), "{p50}");
        let p99 = h.quantile(0.99);
        assert!((990_000..=1_000_000).contains(&p99), "{p99}");
        assert_eq!(h.quantile(1.0), 1_000_000);
        assert_eq!(Histogram::default().quantile(0.5), 0);
    }
}
