//! Service names: every service of one daemon instance lives under a prefix
//! `P` (default [`DEFAULT_INSTANCE`]); `docs/PROTOCOL.md` lists them.

/// Default instance prefix of the service names.
pub const DEFAULT_INSTANCE: &str = "rorag";

/// Why an instance prefix is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum InstanceError {
    /// Empty or longer than 64 characters.
    #[error("instance prefix `{0}` must be 1..=64 characters")]
    Length(String),
    /// A character outside `[A-Za-z0-9_-/]`, or a leading/trailing `/`.
    #[error("instance prefix `{0}` may contain only letters, digits, `_`, `-` and inner `/`")]
    Characters(String),
}

/// The service names of one instance.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    /// `P/sensor`.
    pub sensor: String,
    /// `P/wake`.
    pub wake: String,
    /// `P/command`.
    pub command: String,
    /// `P/command/event`.
    pub command_event: String,
    /// `P/params`.
    pub params: String,
    /// `P/params/ack`.
    pub params_ack: String,
    /// `P/status`.
    pub status: String,
    /// `P/bridge/damper/status`: the damper bridge's account.
    pub damper_bridge_status: String,
    /// `P/bridge/imu/status`: the IMU bridge's account.
    pub imu_bridge_status: String,
}

impl ServiceNames {
    /// The names under `instance` (`rorag` by default).
    pub fn new(instance: &str) -> Self {
        let p = instance.trim_end_matches('/');
        Self {
            sensor: format!("{p}/sensor"),
            wake: format!("{p}/wake"),
            command: format!("{p}/command"),
            command_event: format!("{p}/command/event"),
            params: format!("{p}/params"),
            params_ack: format!("{p}/params/ack"),
            status: format!("{p}/status"),
            damper_bridge_status: format!("{p}/bridge/damper/status"),
            imu_bridge_status: format!("{p}/bridge/imu/status"),
        }
    }
}

/// Checks an instance prefix: 1..=64 characters of `[A-Za-z0-9_-]`, `/`
/// allowed inside (not first or last).
pub fn validate_instance(instance: &str) -> Result<(), InstanceError> {
    let ok_char = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '/';
    if instance.is_empty() || instance.len() > 64 {
        return Err(InstanceError::Length(instance.to_string()));
    }
    if !instance.chars().all(ok_char) || instance.starts_with('/') || instance.ends_with('/') {
        return Err(InstanceError::Characters(instance.to_string()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_prefix_rules() {
        let n = ServiceNames::new("knee_left");
        assert_eq!(n.sensor, "knee_left/sensor");
        assert_eq!(n.params_ack, "knee_left/params/ack");
        assert_eq!(n.damper_bridge_status, "knee_left/bridge/damper/status");
        assert_eq!(n.imu_bridge_status, "knee_left/bridge/imu/status");
        assert!(validate_instance("rorag").is_ok());
        assert!(validate_instance("test/run-1").is_ok());
        assert!(validate_instance("").is_err());
        assert!(validate_instance("/x").is_err());
        assert!(validate_instance("a b").is_err());
    }
}
