//! Civil time as skylit keeps it for sun work: local standard time (no
//! daylight saving) at a fixed offset from UTC, whole seconds, the
//! proleptic Gregorian calendar. ISO 8601 dates (`2026-06-21`) and
//! date-times (`2026-06-21T12:30`, `…T12:30:15`) are read; a time zone in
//! them is refused, the offset is `--utc-offset`'s (ADR 0012).

use std::fmt;

use crate::SunError;

/// Seconds per day.
const DAY_S: i64 = 86_400;

/// A fixed offset of local standard time from UTC, whole minutes.
///
/// Invariant: within ±18:00 (ISO 8601's and chrono's range).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct UtcOffset {
    minutes: i32,
}

impl UtcOffset {
    /// UTC itself.
    pub const UTC: UtcOffset = UtcOffset { minutes: 0 };

    /// An offset of `minutes` east of Greenwich; `None` outside ±18:00.
    pub fn from_minutes(minutes: i32) -> Option<UtcOffset> {
        (minutes.abs() <= 18 * 60).then_some(UtcOffset { minutes })
    }

    /// An offset of `hours` (EPW's time zone field, `-5.0`), to the minute.
    pub fn from_hours(hours: f64) -> Option<UtcOffset> {
        if !hours.is_finite() {
            return None;
        }
        UtcOffset::from_minutes((hours * 60.0).round() as i32)
    }

    /// Minutes east of Greenwich.
    pub fn minutes(self) -> i32 {
        self.minutes
    }

    /// Reads `±HH:MM`, `±HH`, `±HHMM`, `Z` or `UTC`.
    pub fn parse(text: &str) -> Result<UtcOffset, SunError> {
        let bad = || SunError::Parse {
            what: "UTC offset",
            text: text.to_string(),
            expected: "±HH:MM, such as -05:00 or +01:00 (or Z)",
        };
        let t = text.trim();
        if t.eq_ignore_ascii_case("z") || t.eq_ignore_ascii_case("utc") {
            return Ok(UtcOffset::UTC);
        }
        let (sign, rest) = match t.as_bytes().first() {
            Some(b'+') => (1, &t[1..]),
            Some(b'-') => (-1, &t[1..]),
            _ => return Err(bad()),
        };
        let (h, m) = match rest.split_once(':') {
            Some((h, m)) => (h, m),
            None if rest.len() == 4 => rest.split_at(2),
            None => (rest, "0"),
        };
        let h: i32 = digits(h, 1, 2).ok_or_else(bad)?;
        let m: i32 = digits(m, 1, 2).ok_or_else(bad)?;
        if m >= 60 {
            return Err(bad());
        }
        UtcOffset::from_minutes(sign * (h * 60 + m)).ok_or_else(bad)
    }
}

impl fmt::Display for UtcOffset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sign = if self.minutes < 0 { '-' } else { '+' };
        let m = self.minutes.abs();
        write!(f, "{sign}{:02}:{:02}", m / 60, m % 60)
    }
}

/// A moment in local standard time: seconds since 1970-01-01T00:00 of the
/// local clock (not of UTC; [`LocalTime::to_utc_seconds`] converts).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct LocalTime(pub i64);

/// A calendar date and time of day.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Civil {
    /// Year (proleptic Gregorian).
    pub year: i32,
    /// Month, 1–12.
    pub month: u32,
    /// Day of the month, 1–31.
    pub day: u32,
    /// Seconds since midnight, `0..86400`.
    pub second_of_day: u32,
}

impl LocalTime {
    /// The moment of a calendar date and time; `None` for a date that does
    /// not exist (February 30th) or a time of day outside `0..86400`.
    pub fn from_civil(year: i32, month: u32, day: u32, second_of_day: u32) -> Option<LocalTime> {
        if !(1..=12).contains(&month)
            || day < 1
            || day > days_in_month(year, month)
            || second_of_day >= DAY_S as u32
        {
            return None;
        }
        Some(LocalTime(
            days_from_civil(year, month, day) * DAY_S + i64::from(second_of_day),
        ))
    }

    /// Its calendar date and time of day.
    pub fn civil(self) -> Civil {
        let days = self.0.div_euclid(DAY_S);
        let (year, month, day) = civil_from_days(days);
        Civil {
            year,
            month,
            day,
            second_of_day: self.0.rem_euclid(DAY_S) as u32,
        }
    }

    /// Seconds since the Unix epoch (UTC) of this local time at `offset`.
    pub fn to_utc_seconds(self, offset: UtcOffset) -> i64 {
        self.0 - i64::from(offset.minutes) * 60
    }

    /// Reads an ISO 8601 date (`2026-06-21`, midnight) or date-time
    /// (`2026-06-21T12:30` or `…T12:30:15`; a space may stand for `T`).
    /// Returns the moment and whether a time of day was given.
    pub fn parse(text: &str) -> Result<(LocalTime, bool), SunError> {
        let bad = || {
            SunError::Parse {
            what: "date or date-time",
            text: text.to_string(),
            expected: "an ISO 8601 date such as 2026-06-21 or date-time such as 2026-06-21T12:30, local standard time without a zone",
        }
        };
        let t = text.trim();
        let (date, time) = match t.split_once(['T', 't', ' ']) {
            Some((d, tm)) => (d, Some(tm)),
            None => (t, None),
        };
        let mut parts = date.split('-');
        let (Some(y), Some(m), Some(d), None) =
            (parts.next(), parts.next(), parts.next(), parts.next())
        else {
            return Err(bad());
        };
        let year: i32 = digits(y, 4, 4).ok_or_else(bad)?;
        let month: u32 = digits(m, 2, 2).ok_or_else(bad)?;
        let day: u32 = digits(d, 2, 2).ok_or_else(bad)?;
        let second_of_day = match time {
            None => 0,
            Some(tm) => {
                let mut f = tm.split(':');
                let h: u32 = f.next().and_then(|h| digits(h, 2, 2)).ok_or_else(bad)?;
                let mi: u32 = f.next().and_then(|m| digits(m, 2, 2)).ok_or_else(bad)?;
                let s: u32 = match f.next() {
                    Some(s) => digits(s, 2, 2).ok_or_else(bad)?,
                    None => 0,
                };
                if f.next().is_some() || h > 23 || mi > 59 || s > 59 {
                    return Err(bad());
                }
                h * 3600 + mi * 60 + s
            }
        };
        let moment = LocalTime::from_civil(year, month, day, second_of_day).ok_or_else(bad)?;
        Ok((moment, time.is_some()))
    }
}

impl fmt::Display for LocalTime {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let c = self.civil();
        let s = c.second_of_day;
        write!(
            f,
            "{:04}-{:02}-{:02}T{:02}:{:02}",
            c.year,
            c.month,
            c.day,
            s / 3600,
            s / 60 % 60
        )?;
        if !s.is_multiple_of(60) {
            write!(f, ":{:02}", s % 60)?;
        }
        Ok(())
    }
}

/// A span of local standard time, `start` included, `end` excluded.
///
/// Invariant: `start < end`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Period {
    start: LocalTime,
    end: LocalTime,
}

impl Period {
    /// The span `start .. end`; `None` unless `start < end`.
    pub fn new(start: LocalTime, end: LocalTime) -> Option<Period> {
        (start < end).then_some(Period { start, end })
    }

    /// Reads `START[/END]`: ISO 8601 dates or date-times. A date alone as
    /// the end means the whole of that day (`2026-06-21/2026-06-22` is two
    /// days); one date alone is that day.
    pub fn parse(text: &str) -> Result<Period, SunError> {
        let (a, b) = match text.split_once('/') {
            Some((a, b)) => (a, Some(b)),
            None => (text, None),
        };
        let (start, _) = LocalTime::parse(a)?;
        let end = match b {
            None => LocalTime(start.0 + DAY_S),
            Some(b) => {
                let (end, timed) = LocalTime::parse(b)?;
                if timed {
                    end
                } else {
                    LocalTime(end.0 + DAY_S)
                }
            }
        };
        Period::new(start, end).ok_or_else(|| SunError::Parse {
            what: "period",
            text: text.to_string(),
            expected: "START/END with START before END",
        })
    }

    /// Its first moment.
    pub fn start(&self) -> LocalTime {
        self.start
    }

    /// The first moment after it.
    pub fn end(&self) -> LocalTime {
        self.end
    }

    /// Whether `t` lies in it.
    pub fn contains(&self, t: LocalTime) -> bool {
        self.start <= t && t < self.end
    }

    /// Its length in hours.
    pub fn hours(&self) -> f64 {
        (self.end.0 - self.start.0) as f64 / 3600.0
    }

    /// The steps of `step` seconds that cover it, from its start; the last
    /// one ends with the period and may be shorter.
    pub fn steps(&self, step: Step) -> impl Iterator<Item = TimeStep> + '_ {
        let s = i64::from(step.seconds());
        (self.start.0..self.end.0)
            .step_by(s as usize)
            .map(move |a| {
                let b = (a + s).min(self.end.0);
                TimeStep {
                    start: LocalTime(a),
                    seconds: (b - a) as u32,
                }
            })
    }
}

impl fmt::Display for Period {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.start, self.end)
    }
}

/// One step of a period: its start and length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TimeStep {
    /// Its first moment.
    pub start: LocalTime,
    /// Its length, seconds (> 0).
    pub seconds: u32,
}

impl TimeStep {
    /// Its middle, where its sun position is taken, as seconds since the
    /// local epoch (half seconds kept).
    pub fn middle_s(&self) -> f64 {
        self.start.0 as f64 + f64::from(self.seconds) / 2.0
    }

    /// Its length in hours.
    pub fn hours(&self) -> f64 {
        f64::from(self.seconds) / 3600.0
    }
}

/// A time step's length.
///
/// Invariant: between 1 second and 1 day.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Step {
    seconds: u32,
}

impl Default for Step {
    /// 10 minutes, the sun-hours default.
    fn default() -> Step {
        Step { seconds: 600 }
    }
}

impl Step {
    /// A step of `seconds`; `None` outside 1 s ..= 1 day.
    pub fn from_seconds(seconds: u32) -> Option<Step> {
        (1..=DAY_S as u32)
            .contains(&seconds)
            .then_some(Step { seconds })
    }

    /// Its length, seconds.
    pub fn seconds(self) -> u32 {
        self.seconds
    }

    /// Reads `10m`, `10min`, `1h`, `30s` or ISO 8601's `PT10M`.
    pub fn parse(text: &str) -> Result<Step, SunError> {
        let bad = || SunError::Parse {
            what: "step",
            text: text.to_string(),
            expected: "a length such as 10m, 1h, 30s or PT10M, from 1 s to 1 day",
        };
        let t = text.trim().to_ascii_lowercase();
        let t = t.strip_prefix("pt").unwrap_or(&t);
        let split = t.find(|c: char| !c.is_ascii_digit()).ok_or_else(bad)?;
        let (n, unit) = t.split_at(split);
        let n: u32 = digits(n, 1, 6).ok_or_else(bad)?;
        let unit_s = match unit {
            "s" | "sec" => 1,
            "m" | "min" => 60,
            "h" => 3600,
            _ => return Err(bad()),
        };
        n.checked_mul(unit_s)
            .and_then(Step::from_seconds)
            .ok_or_else(bad)
    }
}

impl fmt::Display for Step {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = self.seconds;
        if s.is_multiple_of(3600) {
            write!(f, "{}h", s / 3600)
        } else if s.is_multiple_of(60) {
            write!(f, "{}min", s / 60)
        } else {
            write!(f, "{s}s")
        }
    }
}

/// `text` as a number of `min ..= max` ASCII digits.
fn digits<T: std::str::FromStr>(text: &str, min: usize, max: usize) -> Option<T> {
    let ok = (min..=max).contains(&text.len()) && text.bytes().all(|b| b.is_ascii_digit());
    ok.then(|| text.parse().ok()).flatten()
}

/// Whether `year` has a February 29th.
pub fn is_leap_year(year: i32) -> bool {
    (year % 4 == 0 && year % 100 != 0) || year % 400 == 0
}

/// Days of `month` in `year`.
pub fn days_in_month(year: i32, month: u32) -> u32 {
    match month {
        1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
        4 | 6 | 9 | 11 => 30,
        2 if is_leap_year(year) => 29,
        2 => 28,
        _ => 0,
    }
}

/// Days from 1970-01-01 to a date (H. Hinnant's `days_from_civil`).
fn days_from_civil(year: i32, month: u32, day: u32) -> i64 {
    let y = i64::from(year) - i64::from(month <= 2);
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let m = i64::from(month);
    let doy = (153 * (m + if m > 2 { -3 } else { 9 }) + 2) / 5 + i64::from(day) - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// The date `days` after 1970-01-01 (H. Hinnant's `civil_from_days`).
fn civil_from_days(days: i64) -> (i32, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = (yoe + era * 400 + i64::from(month <= 2)) as i32;
    (year, month, day)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calendar_round_trips_and_knows_the_epoch() {
        assert_eq!(LocalTime::from_civil(1970, 1, 1, 0), Some(LocalTime(0)));
        assert_eq!(LocalTime::from_civil(2000, 3, 1, 0).unwrap().0, 951_868_800);
        for days in [-800_000i64, -1, 0, 59, 365 * 30 + 7, 2_000_000] {
            let (y, m, d) = civil_from_days(days);
            assert_eq!(days_from_civil(y, m, d), days, "{y}-{m}-{d}");
        }
        assert_eq!(LocalTime::from_civil(2026, 2, 29, 0), None);
        assert!(LocalTime::from_civil(2028, 2, 29, 0).is_some());
        assert_eq!(LocalTime::from_civil(2026, 1, 1, 86_400), None);
    }

    #[test]
    fn dates_offsets_periods_and_steps_read_and_refuse() {
        let (t, timed) = LocalTime::parse("2026-06-21T12:30").unwrap();
        assert!(timed);
        assert_eq!(t.to_string(), "2026-06-21T12:30");
        assert!(!LocalTime::parse("2026-06-21").unwrap().1);
        for bad in [
            "2026-6-21",
            "2026-06-31",
            "2026-06-21T24:00",
            "21.06.2026",
            "",
            "2026-06-21T12:30+02:00",
        ] {
            assert!(LocalTime::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(UtcOffset::parse("-05:00").unwrap().minutes(), -300);
        assert_eq!(UtcOffset::parse("+0530").unwrap().minutes(), 330);
        assert_eq!(UtcOffset::parse("+1").unwrap().minutes(), 60);
        assert_eq!(UtcOffset::parse("Z").unwrap(), UtcOffset::UTC);
        for bad in ["5", "+19:00", "+01:60", "-aa"] {
            assert!(UtcOffset::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(UtcOffset::from_minutes(-300).unwrap().to_string(), "-05:00");
        let day = Period::parse("2026-06-21").unwrap();
        assert_eq!(day.hours(), 24.0);
        assert_eq!(
            Period::parse("2026-01-01/2026-12-31").unwrap().hours(),
            8760.0
        );
        assert_eq!(
            Period::parse("2026-06-21T06:00/2026-06-21T07:00")
                .unwrap()
                .hours(),
            1.0
        );
        assert!(Period::parse("2026-06-22/2026-06-21").is_err());
        assert!(Period::parse("2026-06-21T07:00/2026-06-21T07:00").is_err());
        assert_eq!(Step::parse("10m").unwrap().seconds(), 600);
        assert_eq!(Step::parse("PT1H").unwrap().seconds(), 3600);
        assert_eq!(Step::parse("30s").unwrap().to_string(), "30s");
        for bad in ["0m", "10", "m", "2d", "25h", "99999999m"] {
            assert!(Step::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn steps_cover_the_period_and_the_last_one_ends_with_it() {
        let p = Period::parse("2026-06-21T06:00/2026-06-21T06:25").unwrap();
        let steps: Vec<_> = p.steps(Step::parse("10m").unwrap()).collect();
        assert_eq!(steps.len(), 3);
        assert_eq!(steps[2].seconds, 300);
        assert_eq!(steps.iter().map(|s| s.seconds).sum::<u32>(), 1500);
        assert_eq!(steps[0].middle_s() - p.start().0 as f64, 300.0);
    }
}
