//! What the subcommands and the batch manifest share: one definition of each parameter.
//!
//! Every application's flags are a clap `Args` struct that also derives serde's `Deserialize`
//! with the flags' kebab-case names, so `lscli ao --falloff 400` and a manifest job's
//! `"params": { "falloff": 400 }` fill the very same field. The serde defaults come from the
//! clap attributes ([`clap_defaults`]), so the two can never disagree.

use clap::{ArgMatches, Args, Command, FromArgMatches};
use serde::Deserializer;
use serde::de::Visitor;

/// The struct clap would build from no flags at all: every field at its `default_value`
/// (`None` or `false` where there is none). Used as `Default` of the argument structs, so a
/// manifest job that leaves a parameter out gets the subcommand's default.
pub(crate) fn clap_defaults<T: Args + FromArgMatches>() -> T {
    let matches: ArgMatches = T::augment_args(Command::new("defaults"))
        .try_get_matches_from(["defaults"])
        .unwrap_or_else(|e| unreachable!("argument structs have no required flags: {e}"));
    T::from_arg_matches(&matches).unwrap_or_else(|e| unreachable!("clap parsed its own defaults: {e}"))
}

/// Deserialises a flag that takes text (`"400"`, `"inf"`, `"128,64,32"`) from a JSON string
/// or number, so a manifest may write `"falloff": 400` as well as `"falloff": "400"`.
pub(crate) fn text_or_number<'de, D: Deserializer<'de>>(d: D) -> Result<String, D::Error> {
    struct TextOrNumber;
    impl Visitor<'_> for TextOrNumber {
        type Value = String;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("a string or a number")
        }
        fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<String, E> {
            Ok(v.to_owned())
        }
        fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<String, E> {
            Ok(v.to_string())
        }
        fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<String, E> {
            Ok(v.to_string())
        }
        fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<String, E> {
            Ok(v.to_string())
        }
    }
    d.deserialize_any(TextOrNumber)
}

/// Output verbosity of every subcommand: `-q` prints nothing but errors (and `--json`
/// reports, which were asked for), `-v` adds detail.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Verbosity {
    /// `-q/--quiet`: no text output and no progress bars.
    pub(crate) quiet: bool,
    /// Number of `-v` flags.
    pub(crate) verbose: u8,
}

impl Verbosity {
    /// Whether the ordinary text output is printed.
    pub(crate) fn text(self) -> bool {
        !self.quiet
    }

    /// Whether the `-v` detail is printed.
    pub(crate) fn detail(self) -> bool {
        !self.quiet && self.verbose > 0
    }
}

/// The most sweep directions or brute-force azimuths one run may ask for (a bound that keeps
/// a typo from allocating without end; far beyond where any result still changes).
pub(crate) const MAX_DIRECTIONS: usize = 1 << 16;

/// The largest built-in scene, pixels (64 Mpx, e.g. 8192x8192).
pub(crate) const MAX_SCENE_PIXELS: u64 = 1 << 26;

/// Checks a direction or azimuth count given by `flag`.
pub(crate) fn check_count(flag: &str, n: usize) -> Result<(), crate::Failure> {
    if n > MAX_DIRECTIONS {
        return Err(crate::Failure { code: 2, message: format!("{flag} {n} is more than {MAX_DIRECTIONS}") });
    }
    Ok(())
}

/// Parses `--scene WIDTHxHEIGHT`, a built-in scene of at most [`MAX_SCENE_PIXELS`].
pub(crate) fn scene_size(s: &str) -> Result<(u32, u32), crate::Failure> {
    let parsed = s.split_once('x').and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)));
    match parsed {
        Some((w, h)) if w > 0 && h > 0 && w as u64 * h as u64 <= MAX_SCENE_PIXELS => Ok((w, h)),
        Some((w, h)) if w > 0 && h > 0 => Err(crate::Failure {
            code: 2,
            message: format!("--scene {w}x{h} has more than {MAX_SCENE_PIXELS} pixels"),
        }),
        _ => Err(crate::Failure { code: 2, message: format!("--scene must be WIDTHxHEIGHT, got {s:?}") }),
    }
}
