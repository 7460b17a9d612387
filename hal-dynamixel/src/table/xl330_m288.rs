//! XL330-M288 (model 1200), 5 V. Values from the ROBOTIS
//! e-manual; firmware 46 is a plausible version. Current LSB is 1 mA.

use super::{ControlTableModel, Item, Unit};

const ITEMS: &[Item] = &[
    Item::ro("Model Number", 0, 2, 1200),
    Item::ro("Model Information", 2, 4, 0),
    Item::ro("Firmware Version", 6, 1, 46),
    Item::rw("ID", 7, 1, 1, 0, 252),
    Item::rw("Baud Rate", 8, 1, 1, 0, 7),
    Item::rw("Return Delay Time", 9, 1, 250, 0, 254).unit(Unit::TwoMicros),
    Item::rw("Drive Mode", 10, 1, 0, 0, 13),
    Item::rw("Operating Mode", 11, 1, 3, 0, 16),
    Item::rw("Secondary(Shadow) ID", 12, 1, 255, 0, 255),
    Item::rw("Protocol Type", 13, 1, 2, 1, 2),
    Item::rw("Homing Offset", 20, 4, 0, -1_044_479, 1_044_479)
        .signed()
        .unit(Unit::PositionTick),
    Item::rw("Moving Threshold", 24, 4, 10, 0, 1023).unit(Unit::Rpm0229),
    Item::rw("Temperature Limit", 31, 1, 70, 0, 100).unit(Unit::Celsius),
    Item::rw("Max Voltage Limit", 32, 2, 70, 31, 70).unit(Unit::DeciVolt),
    Item::rw("Min Voltage Limit", 34, 2, 35, 31, 70).unit(Unit::DeciVolt),
    Item::rw("PWM Limit", 36, 2, 885, 0, 885).unit(Unit::Pwm0113),
    Item::rw("Current Limit", 38, 2, 1750, 0, 1750).unit(Unit::CentiMilliAmp(100)),
    Item::rw("Velocity Limit", 44, 4, 445, 0, 2047).unit(Unit::Rpm0229),
    Item::rw("Max Position Limit", 48, 4, 4095, 0, 4095).unit(Unit::PositionTick),
    Item::rw("Min Position Limit", 52, 4, 0, 0, 4095).unit(Unit::PositionTick),
    Item::rw("Startup Configuration", 60, 1, 0, 0, 3),
    Item::rw("Shutdown", 63, 1, 52, 0, 255),
    Item::rw("Torque Enable", 64, 1, 0, 0, 1),
    Item::rw("LED", 65, 1, 0, 0, 1),
    Item::rw("Status Return Level", 68, 1, 2, 0, 2),
    Item::ro("Registered Instruction", 69, 1, 0),
    Item::ro("Hardware Error Status", 70, 1, 0),
    Item::rw("Velocity I Gain", 76, 2, 1000, 0, 16383),
    Item::rw("Velocity P Gain", 78, 2, 180, 0, 16383),
    Item::rw("Position D Gain", 80, 2, 0, 0, 16383),
    Item::rw("Position I Gain", 82, 2, 0, 0, 16383),
    Item::rw("Position P Gain", 84, 2, 400, 0, 16383),
    Item::rw("Feedforward 2nd Gain", 88, 2, 0, 0, 16383),
    Item::rw("Feedforward 1st Gain", 90, 2, 0, 0, 16383),
    Item::rw("Bus Watchdog", 98, 1, 0, -1, 127)
        .signed()
        .unit(Unit::Millis20),
    Item::rw("Goal PWM", 100, 2, 0, -885, 885)
        .signed()
        .unit(Unit::Pwm0113),
    Item::rw("Goal Current", 102, 2, 0, -1750, 1750)
        .signed()
        .unit(Unit::CentiMilliAmp(100)),
    Item::rw("Goal Velocity", 104, 4, 0, -2047, 2047)
        .signed()
        .unit(Unit::Rpm0229),
    Item::rw("Profile Acceleration", 108, 4, 0, 0, 32767).unit(Unit::Accel214),
    Item::rw("Profile Velocity", 112, 4, 0, 0, 32767).unit(Unit::Rpm0229),
    Item::rw("Goal Position", 116, 4, 0, -1_048_575, 1_048_575)
        .signed()
        .unit(Unit::PositionTick),
    Item::ro("Realtime Tick", 120, 2, 0).unit(Unit::Millis),
    Item::ro("Moving", 122, 1, 0),
    Item::ro("Moving Status", 123, 1, 0),
    Item::ro("Present PWM", 124, 2, 0)
        .signed()
        .unit(Unit::Pwm0113),
    Item::ro("Present Current", 126, 2, 0)
        .signed()
        .unit(Unit::CentiMilliAmp(100)),
    Item::ro("Present Velocity", 128, 4, 0)
        .signed()
        .unit(Unit::Rpm0229),
    Item::ro("Present Position", 132, 4, 2048)
        .signed()
        .unit(Unit::PositionTick),
    Item::ro("Velocity Trajectory", 136, 4, 0)
        .signed()
        .unit(Unit::Rpm0229),
    Item::ro("Position Trajectory", 140, 4, 0)
        .signed()
        .unit(Unit::PositionTick),
    Item::ro("Present Input Voltage", 144, 2, 50).unit(Unit::DeciVolt),
    Item::ro("Present Temperature", 146, 1, 28).unit(Unit::Celsius),
    Item::ro("Backup Ready", 147, 1, 0),
];

/// XL330-M288 control table (addresses 0..148; indirect items not modelled).
pub static XL330_M288: ControlTableModel = ControlTableModel {
    name: "XL330-M288",
    model_number: 1200,
    firmware: 46,
    size: 148,
    items: ITEMS,
};
