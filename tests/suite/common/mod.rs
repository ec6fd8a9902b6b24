//! Helpers shared by the integration tests.

use std::path::Path;
use std::process::Command;

/// The binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cellad-cont"))
}

/// Run the binary with `args`: its exit code (-1 for a signal), stdout and stderr.
pub fn run(args: &[&str]) -> (i32, String, String) {
    let out = bin().args(args).output().expect("binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `cellad-cont sweep --quiet SCENE --out OUT`, ready to run.
pub fn sweep(scene: &Path, out: &Path) -> Command {
    let mut c = bin();
    c.args([
        "sweep",
        "--quiet",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    c
}

/// Run `sweep` on a scene text written to a fresh file; assert it is rejected with exit
/// code 2, one line on stderr naming the file and containing `expect`, and no output.
pub fn assert_rejected(text: &str, expect: &str) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene-under-test.json");
    std::fs::write(&path, text).unwrap();
    let out = dir.path().join("out");
    let o = sweep(&path, &out).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{text}: {stderr}");
    assert!(
        stderr.contains(expect),
        "{text}: message {stderr:?} lacks {expect:?}"
    );
    assert!(stderr.contains("scene-under-test.json"), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(!out.exists(), "{text}: output written");
}

/// A seeded generator (splitmix64) for the random tests: cases are replayable from
/// CELLAD_SEED, which every failure names.
pub struct SplitMix(pub u64);

impl SplitMix {
    /// The generator of case `i` of `seed`.
    pub fn case(seed: u64, i: u64) -> Self {
        SplitMix(seed ^ i.wrapping_mul(0xd1b5_4a32_d192_ed03))
    }
    /// The next 64 random bits.
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + self.unit() * (hi - lo)
    }
    /// Log-uniform in [lo, hi].
    pub fn log(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + self.unit() * (hi.ln() - lo.ln())).exp()
    }
    /// Any f64 bit pattern half the time (NaN, infinities, subnormals, zeros of both
    /// signs and every magnitude), the other half an edge value or a moderate number.
    pub fn any_f64(&mut self) -> f64 {
        const EDGES: [f64; 10] = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::EPSILON,
        ];
        match self.next() % 4 {
            0 | 1 => f64::from_bits(self.next()),
            2 => EDGES[(self.next() % EDGES.len() as u64) as usize],
            _ => self.uniform(-10.0, 10.0),
        }
    }
    /// A string of up to `most` characters: ASCII, JSON punctuation and arbitrary code
    /// points mixed.
    pub fn text(&mut self, most: usize) -> String {
        let len = (self.next() % (most as u64 + 1)) as usize;
        (0..len)
            .map(|_| match self.next() % 4 {
                0 => {
                    let json = b"{}[]\":,.-+eE0123456789 \n\\";
                    json[(self.next() % json.len() as u64) as usize] as char
                }
                1 => (b' ' + (self.next() % 95) as u8) as char,
                _ => char::from_u32((self.next() % 0x11_0000) as u32).unwrap_or('\u{fffd}'),
            })
            .collect()
    }
}

/// The value of environment variable `name` as a number, or `default`.
pub fn env_number(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .map(|v| {
            v.parse()
                .unwrap_or_else(|_| panic!("{name}={v} is not a number"))
        })
        .unwrap_or(default)
}

/// The shipped scenes, computed once for every test that reads them: the gallery's
/// (`sweeps/*.json`) and the stress set's (`sweeps/extreme/*.json`), each with the folder
/// it came from, in the order of their paths.
pub fn shipped() -> &'static [(&'static str, cellad::results::SceneResult)] {
    static SHIPPED: std::sync::OnceLock<Vec<(&'static str, cellad::results::SceneResult)>> =
        std::sync::OnceLock::new();
    SHIPPED.get_or_init(|| {
        let mut found = Vec::new();
        for dir in ["sweeps", "sweeps/extreme"] {
            let mut paths: Vec<_> = std::fs::read_dir(dir)
                .unwrap()
                .map(|e| e.unwrap().path())
                .filter(|p| p.extension().is_some_and(|e| e == "json"))
                .collect();
            paths.sort();
            found.extend(paths.into_iter().map(|p| (dir, p)));
        }
        let scenes: Vec<_> = found
            .iter()
            .map(|(_, p)| cellad::scene::load(p).unwrap())
            .collect();
        let results = cellad::run::run_scenes(&scenes, &cellad::run::Silent);
        found.into_iter().map(|(d, _)| d).zip(results).collect()
    })
}

/// The shipped scenes of folder `dir` ("sweeps" or "sweeps/extreme"), computed once.
pub fn shipped_in(dir: &str) -> Vec<&'static cellad::results::SceneResult> {
    shipped()
        .iter()
        .filter(|(d, _)| *d == dir)
        .map(|(_, r)| r)
        .collect()
}
