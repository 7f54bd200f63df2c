//! Robot health from the Go2's low-level state (`rt/lowstate`): battery, leg motor
//! temperatures, foot forces, and the thresholds of `[robot.health]` (pure logic, tested
//! without a robot).
//!
//! | threshold | crossed | effect |
//! |---|---|---|
//! | `battery_low_pct` | state of charge at or below | warning (log once, telemetry `HEALTH_WARN`) |
//! | `battery_critical_pct` | at or below | stop reason `BATTERY_CRITICAL`, held until the charge is `HYSTERESIS_PCT` above it again, then latched until START |
//! | `motor_warn_c` | hottest leg motor at or above | warning |
//! | `motor_critical_c` | at or above | stop reason `MOTOR_OVERHEAT`, held until it is `HYSTERESIS_C` below again, then latched until START |
//!
//! Units are unitree's: `bms_state.soc` in percent, `power_v` in volts, `power_a` in amperes,
//! motor temperatures in degrees C. The IDL declares the temperature bytes unsigned; unitree's
//! own packed structs and its CRC packing read them as signed, and so does this module (a
//! motor at -5 degrees C is not at 251). Only the 12 leg motors count (the state has 20
//! slots). Foot forces are raw sensor counts, passed on as they are.

use crate::config::HealthConfig;
use crate::transport::go2::LowState;

/// The leg motors of a Go2 (the state carries 20 slots).
pub const LEG_MOTORS: usize = 12;
/// How far above the critical charge the battery must be to release its stop, percent.
pub const HYSTERESIS_PCT: f64 = 3.0;
/// How far below the critical temperature a motor must be to release its stop, degrees C.
pub const HYSTERESIS_C: f64 = 5.0;

/// What one low-level state says about the robot's health.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Health {
    /// Battery state of charge, percent.
    pub soc_pct: f64,
    /// Pack voltage, V.
    pub voltage_v: f64,
    /// Pack current, A.
    pub current_a: f64,
    /// The hottest leg motor, degrees C.
    pub motor_max_c: f64,
    /// Its index (0-11).
    pub motor_max_index: usize,
    /// Foot forces, raw counts.
    pub foot_force: [i16; 4],
}

impl Health {
    /// The health in `s`.
    pub fn from_low_state(s: &LowState) -> Self {
        let (motor_max_index, motor_max_c) = s.motor_state[..LEG_MOTORS]
            .iter()
            .map(|m| f64::from(m.temperature as i8))
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |best, (i, t)| {
                if t > best.1 { (i, t) } else { best }
            });
        Self {
            soc_pct: f64::from(s.bms_state.soc),
            voltage_v: f64::from(s.power_v),
            current_a: f64::from(s.power_a),
            motor_max_c,
            motor_max_index,
            foot_force: s.foot_force,
        }
    }
}

/// The telemetry level of a verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// Within every threshold.
    Ok,
    /// A warning threshold crossed.
    Warn,
    /// A critical threshold crossed: the robot is stopped.
    Critical,
}

/// The thresholds applied to one health reading.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// The level.
    pub level: Level,
    /// Hold the `BATTERY_CRITICAL` stop.
    pub battery_critical: bool,
    /// Hold the `MOTOR_OVERHEAT` stop.
    pub motor_overheat: bool,
    /// Thresholds crossed (either way) by this reading, for the log and telemetry's events.
    pub changes: Vec<String>,
}

/// Applies `[robot.health]` with hysteresis, and reports each threshold once per crossing.
#[derive(Debug, Clone)]
pub struct HealthMonitor {
    cfg: HealthConfig,
    battery_low: bool,
    battery_critical: bool,
    motor_warm: bool,
    motor_overheat: bool,
}

impl HealthMonitor {
    /// A monitor with `cfg`'s thresholds, nothing crossed yet.
    pub fn new(cfg: HealthConfig) -> Self {
        Self {
            cfg,
            battery_low: false,
            battery_critical: false,
            motor_warm: false,
            motor_overheat: false,
        }
    }

    /// The verdict on `h`.
    pub fn update(&mut self, h: &Health) -> Verdict {
        let c = &self.cfg;
        let mut changes = Vec::new();
        let mut set = |flag: &mut bool, on: bool, text: String| {
            if *flag != on {
                *flag = on;
                changes.push(text);
            }
        };
        let soc = h.soc_pct;
        let low = soc <= c.battery_low_pct
            || (self.battery_low && soc <= c.battery_low_pct + HYSTERESIS_PCT);
        let critical = soc <= c.battery_critical_pct
            || (self.battery_critical && soc < c.battery_critical_pct + HYSTERESIS_PCT);
        set(
            &mut self.battery_low,
            low,
            if low {
                format!(
                    "battery low: {soc:.0} % ({:.1} V), warning at {:.0} %",
                    h.voltage_v, c.battery_low_pct
                )
            } else {
                format!("battery back above {:.0} %: {soc:.0} %", c.battery_low_pct)
            },
        );
        set(
            &mut self.battery_critical,
            critical,
            if critical {
                format!(
                    "battery critical: {soc:.0} % ({:.1} V), stop at {:.0} %",
                    h.voltage_v, c.battery_critical_pct
                )
            } else {
                format!(
                    "battery no longer critical: {soc:.0} % (stop released above {:.0} %)",
                    c.battery_critical_pct + HYSTERESIS_PCT
                )
            },
        );
        let t = h.motor_max_c;
        let warm = t >= c.motor_warn_c || (self.motor_warm && t > c.motor_warn_c - HYSTERESIS_C);
        let hot = t >= c.motor_critical_c
            || (self.motor_overheat && t > c.motor_critical_c - HYSTERESIS_C);
        let m = h.motor_max_index;
        set(
            &mut self.motor_warm,
            warm,
            if warm {
                format!(
                    "motor {m} warm: {t:.0} C, warning at {:.0} C",
                    c.motor_warn_c
                )
            } else {
                format!(
                    "motors cooled below {:.0} C: hottest {t:.0} C",
                    c.motor_warn_c
                )
            },
        );
        set(
            &mut self.motor_overheat,
            hot,
            if hot {
                format!(
                    "motor {m} overheating: {t:.0} C, stop at {:.0} C",
                    c.motor_critical_c
                )
            } else {
                format!(
                    "motor overheat released: hottest {t:.0} C (below {:.0} C)",
                    c.motor_critical_c - HYSTERESIS_C
                )
            },
        );
        let level = if critical || hot {
            Level::Critical
        } else if low || warm {
            Level::Warn
        } else {
            Level::Ok
        };
        Verdict {
            level,
            battery_critical: critical,
            motor_overheat: hot,
            changes,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn health(soc: f64, motor: f64) -> Health {
        Health {
            soc_pct: soc,
            voltage_v: 28.0,
            current_a: -3.0,
            motor_max_c: motor,
            motor_max_index: 4,
            foot_force: [0; 4],
        }
    }

    #[test]
    fn the_low_state_gives_charge_power_and_the_hottest_leg_motor() {
        let mut s = LowState::default();
        s.bms_state.soc = 42;
        s.power_v = 27.5;
        s.power_a = -6.25;
        s.motor_state[7].temperature = 66;
        // A spare slot hotter than every leg motor does not count; a byte read as signed.
        s.motor_state[15].temperature = 120;
        s.motor_state[3].temperature = 0xFB;
        s.foot_force = [10, 20, 30, 40];
        let h = Health::from_low_state(&s);
        assert_eq!(h.soc_pct, 42.0);
        assert_eq!((h.voltage_v, h.current_a), (27.5, -6.25));
        assert_eq!((h.motor_max_index, h.motor_max_c), (7, 66.0));
        assert_eq!(h.foot_force, [10, 20, 30, 40]);
        s.motor_state[7].temperature = 0;
        assert_eq!(
            Health::from_low_state(&s).motor_max_c,
            0.0,
            "-5 C is not the max"
        );
    }

    #[test]
    fn battery_thresholds_warn_then_stop_and_release_with_hysteresis() {
        let mut m = HealthMonitor::new(HealthConfig::default());
        let v = m.update(&health(60.0, 40.0));
        assert_eq!((v.level, v.changes.len()), (Level::Ok, 0));
        let v = m.update(&health(25.0, 40.0));
        assert_eq!(v.level, Level::Warn);
        assert!(v.changes[0].starts_with("battery low: 25 %"), "{v:?}");
        assert!(!v.battery_critical);
        // Reported once per crossing.
        assert!(m.update(&health(24.0, 40.0)).changes.is_empty());
        let v = m.update(&health(10.0, 40.0));
        assert!(v.battery_critical && v.level == Level::Critical, "{v:?}");
        assert_eq!(v.changes, ["battery critical: 10 % (28.0 V), stop at 10 %"]);
        // A reading that flickers up by a percent does not release the stop.
        assert!(m.update(&health(12.0, 40.0)).battery_critical);
        let v = m.update(&health(13.0, 40.0));
        assert!(!v.battery_critical, "released at critical + 3 %");
        assert_eq!(v.level, Level::Warn);
    }

    #[test]
    fn motor_thresholds_warn_then_stop_and_release_with_hysteresis() {
        let mut m = HealthMonitor::new(HealthConfig::default());
        assert_eq!(m.update(&health(80.0, 69.9)).level, Level::Ok);
        let v = m.update(&health(80.0, 70.0));
        assert_eq!(v.level, Level::Warn);
        assert_eq!(v.changes, ["motor 4 warm: 70 C, warning at 70 C"]);
        let v = m.update(&health(80.0, 85.0));
        assert!(v.motor_overheat && v.level == Level::Critical);
        assert!(
            m.update(&health(80.0, 80.5)).motor_overheat,
            "held above 80 C"
        );
        let v = m.update(&health(80.0, 80.0));
        assert!(!v.motor_overheat);
        assert_eq!(v.level, Level::Warn);
        assert_eq!(m.update(&health(80.0, 64.0)).level, Level::Ok);
    }
}
