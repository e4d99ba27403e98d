//! The Unitree Go2's low-level messages, as its SDK lays them out: `unitree_go::msg::dds_::LowCmd_` (812
//! bytes as the C struct, 4-byte aligned, little-endian) with the CRC32 the robot checks on every command,
//! `LowState_` (1180 bytes) read into the estimator's inputs, and the joint order (the robot's legs FR, FL,
//! RR, RL; ours FL, FR, RL, RR). The CRC is over the C struct; on the wire (`go2_dds.rs`) each message is
//! CDR, converted field by field from and to the C struct by the descriptors here ([`LOW_CMD_FIELDS`],
//! [`LOW_STATE_FIELDS`], the IDL's fields in order).

use super::cdr::{self, Field, u8s, u16s, u32s};
use super::estimator::Proprioception;
use crate::geom::Vec3;
use crate::sim::{NUM_FEET, NUM_JOINTS};

/// Motors in a LowCmd (the Go2 uses the first 12).
pub const MOTORS: usize = 20;
/// The packed C struct's size, bytes.
pub const LOW_CMD_BYTES: usize = 812;
/// A motor's mode byte for position-velocity-torque control (servo mode).
pub const MODE_SERVO: u8 = 0x01;

/// Our joint `i` (FL, FR, RL, RR x hip, thigh, calf) is the robot's motor `TO_MOTOR[i]` (FR, FL, RR, RL).
pub const TO_MOTOR: [usize; NUM_JOINTS] = [3, 4, 5, 0, 1, 2, 9, 10, 11, 6, 7, 8];

/// `MotorCmd_`: mode, q, dq, tau, kp, kd (floats are 4-byte primitives), reserve[3].
const MOTOR_CMD: &[Field] = &[u8s(1), u32s(5), u32s(3)];
/// `LowCmd_`: head[2], level_flag, frame_reserve, sn[2], version[2], bandwidth, motor_cmd[20], bms_cmd
/// (off, reserve[3]), wireless_remote[40], led[12], fan[2], gpio, reserve, crc.
pub const LOW_CMD_FIELDS: &[Field] = &[
    u8s(4),
    u32s(4),
    u16s(1),
    Field::Struct { fields: MOTOR_CMD, count: MOTORS },
    Field::Struct { fields: &[u8s(4)], count: 1 },
    u8s(40),
    u8s(12),
    u8s(2),
    u8s(1),
    u32s(1),
    u32s(1),
];
/// `IMUState_`: quaternion[4], gyroscope[3], accelerometer[3], rpy[3], temperature.
const IMU_STATE: &[Field] = &[u32s(13), u8s(1)];
/// `MotorState_`: mode, q, dq, ddq, tau_est, q_raw, dq_raw, ddq_raw, temperature, lost, reserve[2].
const MOTOR_STATE: &[Field] = &[u8s(1), u32s(7), u8s(1), u32s(1), u32s(2)];
/// `BmsState_`: version_high, version_low, status, soc, current, cycle, bq_ntc[2], mcu_ntc[2], cell_vol[15].
const BMS_STATE: &[Field] = &[u8s(4), u32s(1), u16s(1), u8s(2), u8s(2), u16s(15)];
/// `LowState_` as the robot's IDL and the C struct have it: head[2], level_flag, frame_reserve, sn[2],
/// version[2], bandwidth, imu_state, motor_state[20], bms_state, foot_force[4], foot_force_est[4], tick,
/// wireless_remote[40], bit_flag, adc_reel, temperature_ntc1, temperature_ntc2, power_v, power_a,
/// fan_frequency[4], reserve, crc.
pub const LOW_STATE_FIELDS: &[Field] = &[
    u8s(4),
    u32s(4),
    u16s(1),
    Field::Struct { fields: IMU_STATE, count: 1 },
    Field::Struct { fields: MOTOR_STATE, count: MOTORS },
    Field::Struct { fields: BMS_STATE, count: 1 },
    u16s(4),
    u16s(4),
    u32s(1),
    u8s(40),
    u8s(1),
    u32s(1),
    u8s(2),
    u32s(2),
    u16s(4),
    u32s(1),
    u32s(1),
];

/// Per-joint gains, our joint order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    pub kp: [f32; NUM_JOINTS],
    pub kd: [f32; NUM_JOINTS],
}

impl Gains {
    /// The same gains on every leg: per joint kind (hip, thigh, calf).
    pub fn per_kind(kp: [f32; 3], kd: [f32; 3]) -> Self {
        Self { kp: std::array::from_fn(|i| kp[i % 3]), kd: std::array::from_fn(|i| kd[i % 3]) }
    }
}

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
    /// Position targets for our 12 joints with their PD gains, in the robot's motor order.
    pub fn from_targets(targets: &[f32; NUM_JOINTS], gains: &Gains) -> Self {
        let mut c = Self::default();
        for (i, q) in targets.iter().enumerate() {
            let (kp, kd) = (gains.kp[i], gains.kd[i]);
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

    /// The CDR payload the robot reads on `rt/lowcmd` (XCDR1), CRC included.
    pub fn to_cdr(&self) -> Vec<u8> {
        cdr::c_to_cdr(LOW_CMD_FIELDS, &self.to_bytes(), cdr::Version::Xcdr1)
    }
}

/// The packed `LowState_`'s size, bytes.
pub const LOW_STATE_BYTES: usize = 1180;
/// Our foot `k` (FL, FR, RL, RR) is the robot's foot `TO_FOOT[k]` (FR, FL, RR, RL).
pub const TO_FOOT: [usize; NUM_FEET] = [1, 0, 3, 2];

/// Why a LowState was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Go2Error {
    #[error("LowState: {0} bytes, expected {LOW_STATE_BYTES}")]
    Size(usize),
    #[error("LowState: CRC {found:#010x}, computed {computed:#010x}")]
    Crc { found: u32, computed: u32 },
    #[error("LowState: {0}")]
    Cdr(#[from] cdr::Truncated),
}

/// What lure reads of the robot's low-level state.
#[derive(Debug, Clone, PartialEq)]
pub struct LowState {
    /// The IMU's orientation, w, x, y, z.
    pub quaternion_wxyz: [f32; 4],
    pub gyroscope_radps: [f32; 3],
    pub accelerometer_mps2: [f32; 3],
    /// Per motor (the robot's order): position and velocity.
    pub q: [f32; MOTORS],
    pub dq: [f32; MOTORS],
    /// The foot force sensors (the robot's order), raw.
    pub foot_force: [i16; NUM_FEET],
    pub tick: u32,
}

fn f32_at(b: &[u8], at: usize) -> f32 {
    f32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

impl LowState {
    /// Reads the packed struct, its CRC checked.
    pub fn from_bytes(b: &[u8]) -> Result<Self, Go2Error> {
        if b.len() != LOW_STATE_BYTES {
            return Err(Go2Error::Size(b.len()));
        }
        let found = u32::from_le_bytes([b[1176], b[1177], b[1178], b[1179]]);
        let computed = crc32_core(&words(&b[..LOW_STATE_BYTES - 4]));
        if found != computed {
            return Err(Go2Error::Crc { found, computed });
        }
        // head (4), sn and version (16), bandwidth and padding (4), then the IMU at 24.
        let imu = |k: usize| f32_at(b, 24 + 4 * k);
        let (mut q, mut dq) = ([0.0; MOTORS], [0.0; MOTORS]);
        for m in 0..MOTORS {
            // The IMU's 13 floats and its temperature with padding end at 80; 48 bytes a motor.
            let at = 80 + 48 * m;
            q[m] = f32_at(b, at + 4);
            dq[m] = f32_at(b, at + 8);
        }
        // The battery's 44 bytes end at 1084: the foot forces, their estimates, the tick.
        let foot_force = std::array::from_fn(|k| i16::from_le_bytes([b[1084 + 2 * k], b[1085 + 2 * k]]));
        let tick = u32::from_le_bytes([b[1100], b[1101], b[1102], b[1103]]);
        Ok(Self {
            quaternion_wxyz: std::array::from_fn(imu),
            gyroscope_radps: [imu(4), imu(5), imu(6)],
            accelerometer_mps2: [imu(7), imu(8), imu(9)],
            q,
            dq,
            foot_force,
            tick,
        })
    }

    /// Reads a CDR payload from `rt/lowstate`, its CRC checked.
    pub fn from_cdr(payload: &[u8], version: cdr::Version) -> Result<Self, Go2Error> {
        Self::from_bytes(&cdr::cdr_to_c(LOW_STATE_FIELDS, payload, version)?)
    }

    /// The estimator's inputs in our joint and foot order: a foot is in contact when its force sensor reads
    /// more than `contact_threshold`.
    pub fn proprioception(&self, contact_threshold: i16) -> Proprioception {
        let [gx, gy, gz] = self.gyroscope_radps;
        let [ax, ay, az] = self.accelerometer_mps2;
        Proprioception {
            gyro_radps: Vec3::new(gx, gy, gz),
            accel_mps2: Vec3::new(ax, ay, az),
            joint_pos_rad: std::array::from_fn(|i| self.q[TO_MOTOR[i]]),
            joint_vel_radps: std::array::from_fn(|i| self.dq[TO_MOTOR[i]]),
            foot_contacts: std::array::from_fn(|k| self.foot_force[TO_FOOT[k]] > contact_threshold),
        }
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
        let c = LowCmd::from_targets(&targets, &Gains::per_kind([40.0; 3], [1.0; 3]));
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
        // Per joint kind: our FR calf (joint 5) is the robot's motor 2.
        let g = Gains::per_kind([30.0, 35.0, 45.0], [0.5, 0.6, 0.7]);
        let c = LowCmd::from_targets(&targets, &g);
        assert_eq!((c.motors[2].kp, c.motors[2].kd), (45.0, 0.7));
    }

    #[test]
    fn the_descriptors_are_the_c_structs() {
        assert_eq!(cdr::c_size(LOW_CMD_FIELDS), LOW_CMD_BYTES);
        assert_eq!(cdr::c_size(LOW_STATE_FIELDS), LOW_STATE_BYTES);
        let c = LowCmd::from_targets(&[0.25; NUM_JOINTS], &Gains::per_kind([40.0; 3], [1.0; 3]));
        let wire = c.to_cdr();
        // CDR packs motor 0's mode right after the bandwidth (byte 22, its q at 24; the C struct pads the
        // mode to 24, its q to 28): 808 bytes, the C struct's CRC last.
        assert_eq!(wire.len(), 808);
        assert_eq!(wire[22], MODE_SERVO);
        assert_eq!(f32::from_le_bytes([wire[24], wire[25], wire[26], wire[27]]), 0.25);
        assert_eq!(&wire[804..], &c.to_bytes()[808..]);
        assert_eq!(cdr::cdr_to_c(LOW_CMD_FIELDS, &wire, cdr::Version::Xcdr1).unwrap(), c.to_bytes().to_vec());
    }
}
