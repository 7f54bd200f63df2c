//! Field-log file names and retention: each run writes `bridge-YYYYMMDD-HHMMSS.lcmlog`
//! (its UTC start) in `log.dir`, rotated files are `NAME.K.lcmlog`, and the oldest runs'
//! files go when `log.max_runs` would be passed.

use std::path::PathBuf;

use crate::config::LogConfig;
use crate::process::clock::utc_stamp;

impl LogConfig {
    /// The first file of a run that starts at `utime` (µs since the Unix epoch).
    pub fn path_at(&self, utime: i64) -> PathBuf {
        if !self.file.as_os_str().is_empty() {
            return self.file.clone();
        }
        self.dir.join(format!(
            "bridge-{}.lcmlog",
            utc_stamp(utime.div_euclid(1_000_000))
        ))
    }

    /// Removes the logs of the oldest runs in `dir` so that, with the run about to begin,
    /// at most `max_runs` are there; returns the files removed. Only files this bridge
    /// names (`bridge-YYYYMMDD-HHMMSS.lcmlog` and their rotated `....K.lcmlog`) are touched.
    pub fn prune_runs(&self) -> Vec<PathBuf> {
        if self.max_runs == 0 || !self.file.as_os_str().is_empty() {
            return Vec::new();
        }
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return Vec::new();
        };
        // Run stamp -> its files.
        let mut runs: std::collections::BTreeMap<String, Vec<PathBuf>> = Default::default();
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let Some(rest) = name.strip_prefix("bridge-") else {
                continue;
            };
            let stamp = rest.get(..15).unwrap_or_default();
            let tail = rest.get(15..).unwrap_or_default();
            let ours = stamp.len() == 15
                && stamp.bytes().enumerate().all(|(i, b)| {
                    if i == 8 {
                        b == b'-'
                    } else {
                        b.is_ascii_digit()
                    }
                })
                && (tail == ".lcmlog"
                    || tail
                        .strip_prefix('.')
                        .and_then(|t| t.strip_suffix(".lcmlog"))
                        .is_some_and(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit())));
            if ours {
                runs.entry(stamp.to_owned()).or_default().push(e.path());
            }
        }
        let keep = self.max_runs as usize - 1;
        let old = runs.len().saturating_sub(keep);
        let mut removed = Vec::new();
        for (_, files) in runs.into_iter().take(old) {
            for f in files {
                if std::fs::remove_file(&f).is_ok() {
                    removed.push(f);
                }
            }
        }
        removed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_log_files_are_named_by_their_utc_start() {
        let log = LogConfig {
            dir: "/var/log/semgeonav".into(),
            ..LogConfig::default()
        };
        assert_eq!(
            log.path_at(1_797_913_896_123_456),
            PathBuf::from("/var/log/semgeonav/bridge-20261222-043136.lcmlog")
        );
        let fixed = LogConfig {
            file: "/tmp/run.lcmlog".into(),
            ..log
        };
        assert_eq!(fixed.path_at(0), PathBuf::from("/tmp/run.lcmlog"));
        // The oldest runs go, whole (rotated files too); nothing else in the folder.
        let dir = std::env::temp_dir().join(format!("semgeonav-prune-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for name in [
            "bridge-20261220-090000.lcmlog",
            "bridge-20261220-090000.1.lcmlog",
            "bridge-20261221-090000.lcmlog",
            "bridge-20261222-090000.lcmlog",
            "bridge-notes.lcmlog",
            "other.lcmlog",
        ] {
            std::fs::write(dir.join(name), b"x").unwrap();
        }
        let runs = LogConfig {
            dir: dir.clone(),
            max_runs: 2,
            ..LogConfig::default()
        };
        let mut removed: Vec<String> = runs
            .prune_runs()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        removed.sort();
        assert_eq!(
            removed,
            [
                "bridge-20261220-090000.1.lcmlog",
                "bridge-20261220-090000.lcmlog",
                "bridge-20261221-090000.lcmlog"
            ]
        );
        let mut left: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(
            left,
            [
                "bridge-20261222-090000.lcmlog",
                "bridge-notes.lcmlog",
                "other.lcmlog"
            ]
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
