//! `cargo bench --bench step_instructions`: what one step costs in
//! instructions, counted by callgrind (valgrind from Debian), so the figure
//! does not move with the machine's load.
//!
//! 1. `Generator::process` per sample, per synchronization mode, at 1 kHz
//!    and 200 Hz, with the config `rorag calibrate` writes for a real walk
//!    (`RORAG_STEP_WALK`, default the NONAN middle-aged adult of
//!    `RORAG_DATA_DIR`), on that walk resampled to the rate: its first 10 s
//!    warm the generator up (standing -> walking), then every later sample
//!    is one measured step. The bench runs itself under
//!    `valgrind --tool=callgrind --collect-atstart=no
//!    --toggle-collect=*measured_steps*`, so only the steps are counted
//!    (with the loop that feeds them: a load and a call per sample); the
//!    count over all measured steps divided by their number is the mean per
//!    step. Every measured sample must be accepted and make 0 heap
//!    allocations (asserted).
//! 2. A full `rorag replay` of the walk (the release binary, every row, CSV
//!    in and out): the whole process's count, and per row; run with an
//!    environment of `PATH` only, since the start-up code's share depends
//!    on the environment's size.
//! 3. The Python `Generator.process` (and `step`) per sample, when
//!    `RORAG_PYTHON` names an interpreter with the `rorag` package (default
//!    `target/py-venv/bin/python` when it exists): python under callgrind
//!    with two measured sample counts, the difference per sample.
//!
//! Every core figure is measured twice and must come out the same
//! (asserted: the count is a property of the binary and its inputs); the
//! Python figures are whole-process differences that the interpreter moves
//! by about a million instructions run to run, so they are reported as the
//! range of two runs. With
//! `--cache-sim=yes` callgrind also simulates caches; the "estimated cycles"
//! are iai-callgrind's formula on those counts (L1 hit 1, LL hit 5, RAM 35
//! cycles): a model of a generic x86 core, not a measurement.
//!
//! Results: `target/bench-results/step_instructions.json`, and with
//! `RORAG_BENCHMARKS_MD` naming a file, its `step_instructions` section.
//! `RORAG_BENCH_QUICK=1`: 1 kHz only, no Python, no repeat (a smoke run).

use std::fmt::Write as _;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::Command;

use rorag_analysis::warp::{SpeedProfile, warp};
use rorag_core::{Generator, Sample, SyncMode};
use rorag_formats::config_file::ConfigFile;
use rorag_suite::alloc_count::{CountingAllocator, count_allocations};
use rorag_suite::machine;

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// Seconds of the resampled walk that run before the measured steps.
const WARMUP_S: f64 = 10.0;
/// Sample rates measured, Hz.
const RATES_HZ: [f64; 2] = [1000.0, 200.0];
/// Python: the two measured sample counts (their difference is measured).
const PY_SAMPLES: [usize; 2] = [4000, 24000];

/// The event counts callgrind reports for one run (`--cache-sim=yes`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Counts {
    ir: u64,
    dr: u64,
    dw: u64,
    i1mr: u64,
    d1mr: u64,
    d1mw: u64,
    ilmr: u64,
    dlmr: u64,
    dlmw: u64,
}

impl Counts {
    /// iai-callgrind's estimate: L1 hits + 5 LL hits + 35 RAM accesses.
    fn estimated_cycles(&self) -> u64 {
        let l1_miss = self.i1mr + self.d1mr + self.d1mw;
        let ll_miss = self.ilmr + self.dlmr + self.dlmw;
        let l1_hits = (self.ir + self.dr + self.dw).saturating_sub(l1_miss);
        let ll_hits = l1_miss.saturating_sub(ll_miss);
        l1_hits + 5 * ll_hits + 35 * ll_miss
    }

    fn minus(&self, o: &Counts) -> Counts {
        Counts {
            ir: self.ir.saturating_sub(o.ir),
            dr: self.dr.saturating_sub(o.dr),
            dw: self.dw.saturating_sub(o.dw),
            i1mr: self.i1mr.saturating_sub(o.i1mr),
            d1mr: self.d1mr.saturating_sub(o.d1mr),
            d1mw: self.d1mw.saturating_sub(o.d1mw),
            ilmr: self.ilmr.saturating_sub(o.ilmr),
            dlmr: self.dlmr.saturating_sub(o.dlmr),
            dlmw: self.dlmw.saturating_sub(o.dlmw),
        }
    }
}

/// Parses the `events:` and `summary:` lines of a callgrind output file.
fn parse_callgrind(text: &str) -> Result<Counts, String> {
    let events: Vec<&str> = text
        .lines()
        .find_map(|l| l.strip_prefix("events:"))
        .ok_or("no events: line")?
        .split_whitespace()
        .collect();
    let values: Vec<u64> = text
        .lines()
        .find_map(|l| l.strip_prefix("summary:"))
        .ok_or("no summary: line")?
        .split_whitespace()
        .map(|v| {
            v.parse::<u64>()
                .map_err(|e| format!("summary value {v}: {e}"))
        })
        .collect::<Result<_, _>>()?;
    let get = |name: &str| {
        events
            .iter()
            .position(|e| *e == name)
            .map_or(0, |i| values.get(i).copied().unwrap_or(0))
    };
    if !events.contains(&"Ir") {
        return Err(format!("no Ir event in {events:?}"));
    }
    Ok(Counts {
        ir: get("Ir"),
        dr: get("Dr"),
        dw: get("Dw"),
        i1mr: get("I1mr"),
        d1mr: get("D1mr"),
        d1mw: get("D1mw"),
        ilmr: get("ILmr"),
        dlmr: get("DLmr"),
        dlmw: get("DLmw"),
    })
}

/// Runs `cmd` under callgrind (with `extra` options) and returns its counts
/// and stdout. Panics with valgrind's stderr when the run fails.
fn callgrind(out_dir: &Path, tag: &str, extra: &[&str], cmd: &mut Command) -> (Counts, String) {
    let out_file = out_dir.join(format!("callgrind.{tag}.out"));
    let program = cmd.get_program().to_owned();
    let args: Vec<_> = cmd.get_args().map(|a| a.to_owned()).collect();
    let mut vg = Command::new("valgrind");
    if cmd
        .get_envs()
        .any(|(k, v)| k == "RORAG_STEP_CLEAN_ENV" && v.is_some())
    {
        // A whole-process count depends on the environment's size (the
        // start-up code walks it): give the process the same small one
        // whoever starts the bench (cargo adds dozens of variables).
        vg.env_clear().env("PATH", "/usr/local/bin:/usr/bin:/bin");
    }
    vg.arg("--tool=callgrind")
        .arg("--cache-sim=yes")
        .arg(format!("--callgrind-out-file={}", out_file.display()))
        .args(extra)
        .arg(program)
        .args(args);
    for (k, v) in cmd.get_envs().filter(|(k, _)| *k != "RORAG_STEP_CLEAN_ENV") {
        match v {
            Some(v) => vg.env(k, v),
            None => vg.env_remove(k),
        };
    }
    let out = vg
        .output()
        .expect("run valgrind (apt-get install valgrind)");
    assert!(
        out.status.success(),
        "{tag}: valgrind run failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&out_file).expect("callgrind output");
    let counts = parse_callgrind(&text).unwrap_or_else(|e| panic!("{tag}: {e}"));
    (counts, String::from_utf8_lossy(&out.stdout).into_owned())
}

/// The measured steps: everything callgrind counts in the per-step cases.
#[inline(never)]
fn measured_steps(g: &mut Generator, samples: &[Sample]) {
    for s in samples {
        black_box(g.process(black_box(*s)));
    }
}

/// The walk resampled at `rate_hz`, as samples.
fn samples(walk: &Path, rate_hz: f64) -> Vec<Sample> {
    let w = rorag_formats::walk::load_csv(walk).expect("walk CSV");
    let knee = w.knee_deg.clone().unwrap_or_default();
    let r = warp(
        &w.t_s,
        &w.thigh_deg,
        &knee,
        &SpeedProfile::Constant(1.0),
        rate_hz,
    );
    (0..r.t_s.len())
        .map(|i| rorag_analysis::replay::row_sample(r.t_s[i], r.thigh_deg[i], r.knee_deg[i]))
        .collect()
}

/// Inside valgrind: one case `MODE@RATE`, printing `steps allocations`.
fn child(case: &str) {
    let (mode, rate) = case.split_once('@').expect("case MODE@RATE");
    let mode = SyncMode::from_name(mode).expect("mode name");
    let rate_hz: f64 = rate.parse().expect("rate");
    let config = PathBuf::from(std::env::var_os("RORAG_STEP_CONFIG").expect("RORAG_STEP_CONFIG"));
    let walk = PathBuf::from(std::env::var_os("RORAG_STEP_WALK").expect("RORAG_STEP_WALK"));
    let mut cfg = ConfigFile::load(&config).expect("config").core();
    cfg.sync.mode = mode;
    let samples = samples(&walk, rate_hz);
    let warm = (WARMUP_S * rate_hz) as usize;
    assert!(samples.len() > 2 * warm, "walk too short");
    let mut g = Generator::new(&cfg).expect("valid config");
    for s in &samples[..warm] {
        black_box(g.process(*s));
    }
    let before = g.counters();
    let measured = &samples[warm..];
    let ((), allocations) = count_allocations(|| measured_steps(&mut g, measured));
    let after = g.counters();
    assert_eq!(
        (
            after.accepted - before.accepted,
            after.rejected - before.rejected
        ),
        (measured.len() as u64, 0),
        "{case}: every measured sample must be accepted"
    );
    assert_eq!(allocations, 0, "{case}: process allocated");
    println!("{} {}", measured.len(), allocations);
}

/// One measured figure: counts per step (or per row), twice.
struct Figure {
    name: String,
    steps: u64,
    runs: [Counts; 2],
}

impl Figure {
    fn per_step(&self) -> f64 {
        self.runs[0].ir as f64 / self.steps as f64
    }
    fn cycles_per_step(&self) -> f64 {
        self.runs[0].estimated_cycles() as f64 / self.steps as f64
    }
}

fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn main() {
    if let Some(case) = std::env::var_os("RORAG_STEP_CASE") {
        child(&case.to_string_lossy());
        return;
    }
    // `cargo bench` passes `--bench`; `cargo test --benches` does not: then
    // (a test build, no valgrind wanted) only check the harness builds.
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    let quick = std::env::var_os("RORAG_BENCH_QUICK").is_some_and(|v| v == "1");
    let repeats = if quick { 1 } else { 2 };
    assert!(
        Command::new("valgrind")
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success()),
        "step_instructions needs valgrind (apt-get install valgrind)"
    );
    let data = std::env::var_os("RORAG_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join("../shared/data"));
    let walk = std::env::var_os("RORAG_STEP_WALK")
        .map(PathBuf::from)
        .unwrap_or_else(|| data.join("nonan_gaitprint_middle_right.csv"));
    assert!(
        walk.is_file(),
        "walk {} missing (RORAG_DATA_DIR / RORAG_STEP_WALK)",
        walk.display()
    );
    let out_dir = repo_root().join("target/bench-results");
    let work = out_dir.join("step_instructions");
    std::fs::create_dir_all(&work).expect("bench-results dir");
    let config = work.join("calibrated.toml");
    rorag_cli::offline::calibrate_file(&walk, &config, None, None, 0.0, f64::INFINITY)
        .expect("rorag calibrate of the walk");
    let exe = std::env::current_exe().expect("bench exe");

    // 1. Generator::process per mode and rate.
    let mut steps = Vec::new();
    let rates: &[f64] = if quick { &RATES_HZ[..1] } else { &RATES_HZ };
    for &rate in rates {
        for mode in SyncMode::ALL {
            let case = format!("{}@{rate}", mode.name());
            let mut runs = [Counts::default(); 2];
            let mut n = 0;
            for (r, slot) in runs.iter_mut().enumerate().take(repeats) {
                let mut cmd = Command::new(&exe);
                cmd.env("RORAG_STEP_CASE", &case)
                    .env("RORAG_STEP_CONFIG", &config)
                    .env("RORAG_STEP_WALK", &walk);
                let (c, stdout) = callgrind(
                    &work,
                    &format!("{}-{rate}-{r}", mode.name()),
                    &["--collect-atstart=no", "--toggle-collect=*measured_steps*"],
                    &mut cmd,
                );
                n = stdout
                    .split_whitespace()
                    .next()
                    .and_then(|v| v.parse().ok())
                    .expect("child prints its step count");
                *slot = c;
            }
            if repeats == 1 {
                runs[1] = runs[0];
            }
            let f = Figure {
                name: case,
                steps: n,
                runs,
            };
            eprintln!(
                "step_instructions {:>22}: {:.0} instructions/step over {} steps (runs {} / {})",
                f.name,
                f.per_step(),
                f.steps,
                f.runs[0].ir,
                f.runs[1].ir
            );
            steps.push(f);
        }
    }

    // 2. A full `rorag replay` of the walk (default mode), the release binary.
    let bin = rorag_suite::rorag_bin();
    let rows = rorag_formats::walk::load_csv(&walk)
        .expect("walk")
        .t_s
        .len() as u64;
    let mut replay_runs = [Counts::default(); 2];
    for (r, slot) in replay_runs.iter_mut().enumerate().take(repeats) {
        let mut cmd = Command::new(&bin);
        cmd.env("RORAG_STEP_CLEAN_ENV", "1")
            .arg("replay")
            .arg("--config")
            .arg(&config)
            .arg("--input")
            .arg(&walk)
            .arg("--output")
            .arg(work.join("replay.csv"));
        *slot = callgrind(&work, &format!("replay-{r}"), &[], &mut cmd).0;
    }
    if repeats == 1 {
        replay_runs[1] = replay_runs[0];
    }
    let replay = Figure {
        name: "rorag replay".into(),
        steps: rows,
        runs: replay_runs,
    };
    eprintln!(
        "step_instructions rorag replay: {} instructions, {:.0} per row ({rows} rows)",
        replay.runs[0].ir,
        replay.per_step()
    );

    // 3. Python Generator.process / step per sample (difference of two counts).
    let python = std::env::var_os("RORAG_PYTHON")
        .map(PathBuf::from)
        .or_else(|| {
            let p = repo_root().join("target/py-venv/bin/python");
            p.exists().then_some(p)
        })
        .filter(|p| {
            !quick
                && Command::new(p)
                    .args(["-c", "import rorag"])
                    .output()
                    .is_ok_and(|o| o.status.success())
        });
    let mut py_figures = Vec::new();
    if let Some(py) = &python {
        let script = repo_root().join("benches/step_instructions.py");
        for method in ["process", "step"] {
            let mut runs = [Counts::default(); 2];
            for (r, slot) in runs.iter_mut().enumerate().take(repeats) {
                let mut by_n = [Counts::default(); 2];
                for (k, n) in PY_SAMPLES.iter().enumerate() {
                    let mut cmd = Command::new(py);
                    // A fixed string-hash seed: with a random one, dict
                    // layouts and so the interpreter's own count change
                    // from run to run.
                    cmd.env("PYTHONHASHSEED", "0");
                    cmd.arg(&script)
                        .arg(&config)
                        .arg(&walk)
                        .arg("1000")
                        .arg("phase-lock")
                        .arg(method)
                        .arg(n.to_string());
                    by_n[k] = callgrind(&work, &format!("py-{method}-{n}-{r}"), &[], &mut cmd).0;
                }
                *slot = by_n[1].minus(&by_n[0]);
            }
            let f = Figure {
                name: format!("python {method}"),
                steps: (PY_SAMPLES[1] - PY_SAMPLES[0]) as u64,
                runs,
            };
            eprintln!(
                "step_instructions python Generator.{method}: {:.0} instructions/sample (runs {} / {})",
                f.per_step(),
                f.runs[0].ir,
                f.runs[1].ir
            );
            py_figures.push(f);
        }
    } else {
        eprintln!(
            "step_instructions: Python skipped (set RORAG_PYTHON to a python with rorag installed)"
        );
    }

    // The core's counts are a property of the binary and its inputs. The
    // Python ones are whole-process differences: the interpreter's start-up
    // and allocator vary by about a million instructions between runs even
    // with a fixed hash seed, so they are reported as the range of the runs.
    // A whole `rorag replay` is a process too: std's hash maps are seeded at
    // random (in its argument and configuration parsing), which moves its
    // count by a few instructions in 150 million from run to run.
    for f in steps.iter() {
        assert_eq!(
            f.runs[0], f.runs[1],
            "{}: the same run counted differently twice",
            f.name
        );
    }
    let (a, b) = (replay.runs[0].ir, replay.runs[1].ir);
    assert!(
        a.abs_diff(b) * 1_000_000 <= a.max(b),
        "rorag replay: the same run counted {a} and {b} instructions"
    );

    let walk_name = walk.file_name().unwrap_or_default().to_string_lossy();
    let mut json = format!(
        "{{\"walk\": \"{walk_name}\", \"valgrind\": \"{}\", \"machine\": \"{}\", \"process\": {{",
        valgrind_version(),
        machine()
    );
    for (k, f) in steps.iter().enumerate() {
        let _ = write!(
            json,
            "{}\"{}\": {{\"instructions_per_step\": {:.1}, \"estimated_cycles_per_step\": {:.1}, \"steps\": {}, \"instructions\": [{}, {}], \"allocations\": 0}}",
            if k == 0 { "" } else { ", " },
            f.name,
            f.per_step(),
            f.cycles_per_step(),
            f.steps,
            f.runs[0].ir,
            f.runs[1].ir
        );
    }
    let _ = write!(
        json,
        "}}, \"replay\": {{\"rows\": {}, \"instructions\": [{}, {}], \"instructions_per_row\": {:.1}, \"estimated_cycles\": {}}}",
        replay.steps,
        replay.runs[0].ir,
        replay.runs[1].ir,
        replay.per_step(),
        replay.runs[0].estimated_cycles()
    );
    json.push_str(", \"python\": {");
    for (k, f) in py_figures.iter().enumerate() {
        let _ = write!(
            json,
            "{}\"{}\": {{\"instructions_per_sample\": {:.1}, \"samples\": {}, \"instructions\": [{}, {}]}}",
            if k == 0 { "" } else { ", " },
            f.name.trim_start_matches("python "),
            f.per_step(),
            f.steps,
            f.runs[0].ir,
            f.runs[1].ir
        );
    }
    json.push_str("}}\n");
    std::fs::write(out_dir.join("step_instructions.json"), &json)
        .expect("write step_instructions.json");

    if let Some(path) = std::env::var_os("RORAG_BENCHMARKS_MD") {
        let md = markdown(&walk_name, &steps, &replay, &py_figures);
        rorag_cli::report::update_section(Path::new(&path), "step_instructions", &md)
            .expect("update BENCHMARKS.md");
    }
    eprintln!(
        "step_instructions: {}",
        out_dir.join("step_instructions.json").display()
    );
}

/// Cortex-A53 estimate: A53 IPC range (see BENCHMARKS.md) at 1.2 GHz.
const A53_GHZ: f64 = 1.2;
const A53_IPC: [f64; 2] = [0.5, 1.0];

fn markdown(walk: &str, steps: &[Figure], replay: &Figure, py: &[Figure]) -> String {
    let mut md = format!(
        "## Step instructions (`cargo bench --bench step_instructions`)\n\n\
         Instructions counted by callgrind ({}), x86-64 build, on {machine}: the same count on every \
         run (each figure measured twice, asserted equal), whatever the machine's load. \
         `Generator::process` with the config `rorag calibrate` writes for `{walk}`, on that walk \
         resampled to the rate, first 10 s as warm-up, then every sample one step (all accepted, \
         0 allocations); the count includes the loop feeding it (a load and a call per step). \
         Estimated cycles: iai-callgrind's formula on callgrind's cache simulation (a generic x86 \
         model). Cortex-A53 at {A53_GHZ} GHz: instructions / IPC {}-{} / clock (assumptions below).\n\n\
         | mode | rate | instructions/step | est. cycles/step | A53 1.2 GHz ns/step | steps |\n\
         |---|---|---|---|---|---|\n",
        valgrind_version(),
        A53_IPC[0],
        A53_IPC[1],
        machine = machine(),
    );
    for f in steps {
        let (mode, rate) = f.name.split_once('@').unwrap_or((&f.name, ""));
        let per = f.per_step();
        let _ = writeln!(
            md,
            "| {mode} | {} Hz | {per:.0} | {:.0} | {:.0}-{:.0} | {} |",
            rate.trim_end_matches(".0"),
            f.cycles_per_step(),
            per / (A53_IPC[1] * A53_GHZ),
            per / (A53_IPC[0] * A53_GHZ),
            f.steps
        );
    }
    let _ = writeln!(
        md,
        "\nFull `rorag replay --config <calibrated> --input {walk}` (release binary, default mode, \
         {} rows; process start, CSV parse and write included): {} instructions, {:.0} per row.",
        replay.steps,
        replay.runs[0].ir,
        replay.per_step()
    );
    let _ = writeln!(
        md,
        "\nCortex-A53 estimate (ns/step = instructions / (IPC x {A53_GHZ} GHz)), assumptions: \
         (1) the A64 build executes as many instructions as the x86-64 one (not measured: qemu-user \
         here counts none; x86 folds loads into arithmetic, A64 does not, so +-25 % is plausible); \
         (2) IPC {}-{}: the A53 is an in-order core issuing at most 2 instructions per cycle \
         (AnandTech, Exynos 5433 review, https://www.anandtech.com/show/8718/the-samsung-galaxy-note-4-exynos-review/3; \
         Chips and Cheese, https://chipsandcheese.com/2023/05/28/arms-cortex-a53-tiny-but-important/), \
         and a step is scalar double-precision arithmetic in dependent chains (RK4 stages, libm \
         sin/cos/atan2, filters) that it cannot overlap: half its peak at best, a quarter at worst \
         (assumed, not measured); (3) the step's code and data stay in L1 at 1 kHz (a few KiB). \
         `perf stat -e instructions,cycles` on the board replaces all three.",
        A53_IPC[0], A53_IPC[1]
    );
    if py.is_empty() {
        md.push_str("\nPython: not measured in this run (no `RORAG_PYTHON`).\n");
    } else {
        md.push_str(
            "\nPython (`rorag` extension, abi3, release; phase-lock at 1 kHz; python under callgrind \
             with 4000 and 24000 measured samples, the difference per sample; the range of two \
             runs, since the interpreter's own count moves by about a million instructions \
             between runs):\n\n\
             | call | instructions/sample |\n|---|---|\n",
        );
        for f in py {
            let call = match f.name.trim_start_matches("python ") {
                "process" => "`Generator.process(t, thigh, knee)` (arrays)",
                _ => "`Generator.step(t_s, thigh_deg, knee_deg)` (one call a sample)",
            };
            let (a, b) = (
                f.runs[0].ir as f64 / f.steps as f64,
                f.runs[1].ir as f64 / f.steps as f64,
            );
            let _ = writeln!(md, "| {call} | {:.0}-{:.0} |", a.min(b), a.max(b));
        }
    }
    md
}

fn valgrind_version() -> String {
    Command::new("valgrind")
        .arg("--version")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}
