//! The Unitree Go2's low-level messages, as its SDK lays them out: `unitree_go::msg::dds_::LowCmd_` (812
//! bytes as the C struct, 4-byte aligned, little-endian) with the CRC32 the robot checks on every command,
//! and the joint order (the robot's legs FR, FL, RR, RL; ours FL, FR, RL, RR). The DDS transport
//! (`rt/lowcmd`, `rt/lowstate`) that would carry them is not built yet: this is the layout it will send.

use crate::sim::NUM_JOINTS;

/// Motors in a LowCmd (the Go2 uses the first 12).
pub const MOTORS: usize = 20;
/// The packed C struct's size, bytes.
pub const LOW_CMD_BYTES: usize = 812;
/// A motor's mode byte for position-velocity-torque control (servo mode).
pub const MODE_SERVO: u8 = 0x01;

/// Our joint `i` (FL, FR, RL, RR x hip, thigh, calf) is the robot's motor `TO_MOTOR[i]` (FR, FL, RR, RL).
pub const TO_MOTOR: [usize; NUM_JOINTS] = [3, 4, 5, 0, 1, 2, 9, 10, 11, 6, 7, 8];

/// One motor's command.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MotorCmd {
    pub mode: u8,
    pub q: f32,
    pub dq: f32,
    pub tau: f32,
    pub kp: f32,
    pub kd: f32,
}

/// A low-level command.
#[derive(Debug, Clone, PartialEq)]
pub struct LowCmd {
    pub head: [u8; 2],
    pub level_flag: u8,
    pub motors: [MotorCmd; MOTORS],
}

impl Default for LowCmd {
    fn default() -> Self {
        // The SDK's examples: head 0xFE 0xEF, level flag 0xFF (low level).
        Self { head: [0xFE, 0xEF], level_flag: 0xFF, motors: [MotorCmd::default(); MOTORS] }
    }
}

impl LowCmd {
    /// Position targets for our 12 joints with PD gains, in the robot's motor order.
    pub fn from_targets(targets: &[f32; NUM_JOINTS], kp: f32, kd: f32) -> Self {
        let mut c = Self::default();
        for (i, q) in targets.iter().enumerate() {
            c.motors[TO_MOTOR[i]] = MotorCmd { mode: MODE_SERVO, q: *q, dq: 0.0, tau: 0.0, kp, kd };
        }
        c
    }

    /// Damping: zero stiffness, `kd` on every joint.
    pub fn damping(kd: f32) -> Self {
        let mut c = Self::default();
        for i in 0..NUM_JOINTS {
            c.motors[TO_MOTOR[i]] = MotorCmd { mode: MODE_SERVO, kd, ..MotorCmd::default() };
        }
        c
    }

    /// The C struct's bytes, its CRC (over every 32-bit word before the CRC field) in the last four.
    pub fn to_bytes(&self) -> [u8; LOW_CMD_BYTES] {
        let mut b = [0u8; LOW_CMD_BYTES];
        b[0..2].copy_from_slice(&self.head);
        b[2] = self.level_flag;
        // frame_reserve, sn[2], version[2], bandwidth and its padding: zero.
        let mut at = 24;
        for m in &self.motors {
            b[at] = m.mode;
            for (k, v) in [m.q, m.dq, m.tau, m.kp, m.kd].iter().enumerate() {
                b[at + 4 + 4 * k..at + 8 + 4 * k].copy_from_slice(&v.to_le_bytes());
            }
            // reserve[3]: zero.
            at += 36;
        }
        // bms_cmd (4), wireless_remote (40), led (12), fan (2), gpio (1), padding (1), reserve (4): zero.
        debug_assert_eq!(at + 4 + 40 + 12 + 2 + 1 + 1 + 4 + 4, LOW_CMD_BYTES);
        let crc = crc32_core(&words(&b[..LOW_CMD_BYTES - 4]));
        b[LOW_CMD_BYTES - 4..].copy_from_slice(&crc.to_le_bytes());
        b
    }
}

/// Little-endian 32-bit words.
fn words(bytes: &[u8]) -> Vec<u32> {
    bytes.chunks_exact(4).map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]])).collect()
}

/// Unitree's CRC32: polynomial 0x04C11DB7, initial value 0xFFFFFFFF, no reflection and no final XOR, each
/// 32-bit word fed most significant bit first.
pub fn crc32_core(data: &[u32]) -> u32 {
    const POLY: u32 = 0x04C1_1DB7;
    let mut crc = 0xFFFF_FFFFu32;
    for &word in data {
        for bit in (0..32).rev() {
            let top = crc & 0x8000_0000 != 0;
            crc <<= 1;
            if top {
                crc ^= POLY;
            }
            if word & (1 << bit) != 0 {
                crc ^= POLY;
            }
        }
    }
    crc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_layout_and_the_motor_order() {
        let targets: [f32; 12] = std::array::from_fn(|i| i as f32 * 0.1);
        let c = LowCmd::from_targets(&targets, 40.0, 1.0);
        // Our FL hip is the robot's motor 3; our FR hip its motor 0.
        assert_eq!(c.motors[3].q, 0.0);
        assert!((c.motors[0].q - 0.3).abs() < 1e-6);
        // Our RL hip (0.6) is the robot's motor 9, our RR hip (0.9) its motor 6.
        assert!((c.motors[9].q - 0.6).abs() < 1e-6 && (c.motors[6].q - 0.9).abs() < 1e-6);
        let b = c.to_bytes();
        assert_eq!(b.len(), 812);
        assert_eq!(&b[0..3], &[0xFE, 0xEF, 0xFF]);
        // Motor 0 starts at byte 24: mode, padding, q.
        assert_eq!(b[24], MODE_SERVO);
        assert_eq!(f32::from_le_bytes([b[28], b[29], b[30], b[31]]), c.motors[0].q);
        // The CRC covers everything before it: one flipped bit changes it.
        let crc = u32::from_le_bytes([b[808], b[809], b[810], b[811]]);
        let mut other = c.clone();
        other.motors[5].kd = 1.5;
        let b2 = other.to_bytes();
        assert_ne!(crc, u32::from_le_bytes([b2[808], b2[809], b2[810], b2[811]]));
        // Every joint appears once.
        let mut seen = TO_MOTOR;
        seen.sort_unstable();
        assert_eq!(seen, std::array::from_fn(|i| i));
        assert!(LowCmd::damping(2.0).motors.iter().take(12).all(|m| m.kp == 0.0 && m.kd == 2.0));
    }
}
