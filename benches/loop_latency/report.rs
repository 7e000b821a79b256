//! The report: a Markdown table (stdout, BENCHMARKS.md `latency` section),
//! `loop_latency.json`, and the machine line every figure names.

use crate::deadline::{DEADLINE_NS, DeadlineStats};
use crate::{Settings, Stats, Variant};

fn us(ns: u64) -> f64 {
    ns as f64 / 1e3
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 {
        f64::NAN
    } else {
        a as f64 / b as f64
    }
}

fn find(results: &[(Variant, Stats)], v: Variant) -> Option<Stats> {
    results.iter().find(|(w, _)| *w == v).map(|(_, s)| *s)
}

/// `loop_latency.json`.
pub(crate) fn json(results: &[(Variant, Stats)]) -> String {
    let entries: Vec<String> = results
        .iter()
        .map(|(v, s)| {
            format!(
                "  \"{}\": {{\"p50_us\": {:.3}, \"p99_us\": {:.3}, \"p999_us\": {:.3}, \"max_us\": {:.3}, \"samples\": {}, \"missed_deadlines\": {}}}",
                v.key(),
                us(s.p50_ns),
                us(s.p99_ns),
                us(s.p999_ns),
                us(s.max_ns),
                s.samples,
                s.missed
            )
        })
        .collect();
    format!("{{\n{}\n}}\n", entries.join(",\n"))
}

/// One line about the machine and the run.
pub(crate) fn machine(settings: &Settings) -> String {
    let read = |p: &str| std::fs::read_to_string(p).unwrap_or_default();
    let model = read("/proc/cpuinfo")
        .lines()
        .find_map(|l| l.strip_prefix("model name"))
        .map(|l| l.trim_start_matches([' ', '\t', ':']).to_string())
        .unwrap_or_else(|| "unknown CPU".into());
    // Online CPUs (not this pinned thread's mask).
    // SAFETY: plain sysconf(3).
    let cpus = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
    let kernel = read("/proc/sys/kernel/osrelease").trim().to_string();
    let load = read("/proc/loadavg")
        .split_whitespace()
        .next()
        .unwrap_or("?")
        .to_string();
    let pinning = match (settings.sensor_cpu, settings.answer_cpu) {
        (Some(s), Some(a)) => format!("sensor on CPU {s}, answering side on CPU {a}"),
        _ => "not pinned (one CPU: the busy variants share it)".into(),
    };
    let sched = if settings.fifo_priority > 0 {
        format!("SCHED_FIFO {} + mlockall", settings.fifo_priority)
    } else {
        "default scheduler (no SCHED_FIFO, no mlockall)".into()
    };
    let name = std::env::var("RORAG_MACHINE")
        .ok()
        .filter(|n| !n.trim().is_empty())
        .unwrap_or_else(|| "unnamed machine (set RORAG_MACHINE)".into());
    format!(
        "{name}: {cpus} CPUs ({model}), Linux {kernel}, load average {load} at start; {pinning}; {sched}"
    )
}

/// The `latency` section of BENCHMARKS.md.
pub(crate) fn markdown(results: &[(Variant, Stats)], settings: &Settings) -> String {
    let mut s = String::new();
    s.push_str("## End-to-end loop latency (`cargo bench --bench loop_latency`)\n\n");
    s.push_str(&format!(
        "Sample publish -> command receive, {} samples per variant after {} warm-up, paced at 1 kHz; {}{}.\n\n",
        settings.samples,
        settings.warmup,
        machine(settings),
        if settings.quick {
            "; quick mode (`RORAG_BENCH_QUICK=1`)"
        } else {
            ""
        }
    ));
    s.push_str("| variant | p50 µs | p99 µs | p99.9 µs | max µs | samples | missed deadlines | p50 / p99 vs UDP |\n");
    s.push_str("|---|---:|---:|---:|---:|---:|---:|---|\n");
    for (v, st) in results {
        let vs = match v
            .baseline()
            .and_then(|b| find(results, b).map(|bs| (b, bs)))
        {
            Some((b, bs)) => format!(
                "{:.2}x / {:.2}x `{}`",
                ratio(st.p50_ns, bs.p50_ns),
                ratio(st.p99_ns, bs.p99_ns),
                b.key()
            ),
            None => "—".into(),
        };
        s.push_str(&format!(
            "| {} (`{}`) | {:.1} | {:.1} | {:.1} | {:.1} | {} | {} | {vs} |\n",
            v.label(),
            v.key(),
            us(st.p50_ns),
            us(st.p99_ns),
            us(st.p999_ns),
            us(st.max_ns),
            st.samples,
            st.missed
        ));
    }
    s.push('\n');
    s.push_str("A missed deadline is a command that arrived more than 1 ms after its sample was published (after the next sample was due), or never.\n\n");
    if let (Some(ib), Some(ub)) = (
        find(results, Variant::IceoryxBusy),
        find(results, Variant::UdpBusy),
    ) {
        let r = ratio(ib.p50_ns, ub.p50_ns);
        s.push_str(&format!(
            "- Target busy-poll p50 <= 0.5x UDP busy p50: {} ({r:.2}x).\n",
            if r <= 0.5 { "**met**" } else { "**not met**" }
        ));
        s.push_str(&format!(
            "- Target no missed deadline at 1 kHz in busy-poll mode: {} ({} of {}).\n",
            if ib.missed == 0 {
                "**met**"
            } else {
                "**not met**"
            },
            ib.missed,
            ib.samples
        ));
    }
    if let (Some(ie), Some(ub)) = (
        find(results, Variant::IceoryxEvent),
        find(results, Variant::UdpBlocking),
    ) {
        s.push_str(&format!(
            "- Event-driven vs UDP blocking: p50 {:.2}x, p99 {:.2}x (reported, no target).\n",
            ratio(ie.p50_ns, ub.p50_ns),
            ratio(ie.p99_ns, ub.p99_ns)
        ));
    }
    for (v, st) in results {
        if let Some(d) = st.daemon {
            s.push_str(&format!(
                "- `{}`, the daemon's own view (`P/status`, sample received -> command sent, warm-up included): p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs; {} samples, {} sequence numbers lost.\n",
                v.key(),
                us(d.loop_p50_ns),
                us(d.loop_p99_ns),
                us(d.loop_max_ns),
                d.samples,
                d.sequence_lost
            ));
        }
    }
    s
}

/// `loop_deadline.json`.
pub(crate) fn deadline_json(results: &[(&str, DeadlineStats)]) -> String {
    let entries: Vec<String> = results
        .iter()
        .map(|(key, s)| {
            format!(
                "  \"{key}\": {{\"late_p50_us\": {:.3}, \"late_p90_us\": {:.3}, \"late_p99_us\": {:.3}, \"late_p999_us\": {:.3}, \"late_max_us\": {:.3}, \"trials\": {}, \"lost\": {}, \"daemon_late_max_us\": {:.3}}}",
                us(s.p50_ns),
                us(s.p90_ns),
                us(s.p99_ns),
                us(s.p999_ns),
                us(s.max_ns),
                s.trials,
                s.lost,
                s.daemon.map_or(f64::NAN, |d| us(d.deadline_late_max_ns))
            )
        })
        .collect();
    format!("{{\n{}\n}}\n", entries.join(",\n"))
}

/// The `deadline` section of BENCHMARKS.md.
pub(crate) fn deadline_markdown(results: &[(&str, DeadlineStats)], settings: &Settings) -> String {
    let mut s = String::new();
    s.push_str(
        "## Sensor deadline (`cargo bench --bench loop_latency`, `RORAG_BENCH_ONLY=deadline`)\n\n",
    );
    s.push_str(&format!(
        "The sensor sends 30 samples at 1 kHz, then goes silent; lateness = (receipt of the first safe-state command by the client: asleep on `P/command/event` in event mode, spinning in busy mode) - (publish of the last sample) - `loop.deadline_ms` ({} ms); {}{}.\n\n",
        DEADLINE_NS / 1_000_000,
        machine(settings),
        if settings.quick {
            "; quick mode (`RORAG_BENCH_QUICK=1`)"
        } else {
            ""
        }
    ));
    s.push_str("| wait | late p50 µs | p90 µs | p99 µs | p99.9 µs | max µs | trials | lost | daemon `deadline_late_max` µs | daemon deadline misses |\n");
    s.push_str("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for (key, st) in results {
        let (dl, dm) = st.daemon.map_or(("?".to_string(), "?".to_string()), |d| {
            (
                format!("{:.1}", us(d.deadline_late_max_ns)),
                d.deadline_misses.to_string(),
            )
        });
        s.push_str(&format!(
            "| `{key}` | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {} | {} | {dl} | {dm} |\n",
            us(st.p50_ns),
            us(st.p90_ns),
            us(st.p99_ns),
            us(st.p999_ns),
            us(st.max_ns),
            st.trials,
            st.lost
        ));
    }
    s.push('\n');
    s.push_str("The daemon's `deadline_late_max` is its own worst case over the run (deadline passed -> safe state handled, the repeats every deadline of silence included); the client's figure adds the sample's publish -> receive and the command's send -> receipt.\n");
    s
}
