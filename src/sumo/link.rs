//! What both TraCI clients share: the operations of the three modes
//! ([`TraciLink`]), what they return, and the protocol ids both send
//! (docs/sumo.md), defined once for the `traci-rs` client (traci.rs) and
//! the wire-format one (raw.rs).

/// What a vehicle subscription returns each step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VehState {
    pub road: String,
    pub lane_pos: f64,
    pub speed: f64,
    /// Fuel (mg/s) and CO2 (mg/s) of the last step, when subscribed.
    pub fuel: f64,
    pub co2: f64,
}

/// Counters of the last step from the simulation subscription.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SimCounts {
    pub colliding: i32,
    pub teleporting: i32,
}

// variable and command ids (TraCI constants)
pub const VAR_SPEED: u8 = 0x40;
pub const VAR_ROAD_ID: u8 = 0x50;
pub const VAR_LANEPOSITION: u8 = 0x56;
pub const VAR_CO2: u8 = 0x60;
pub const VAR_FUEL: u8 = 0x65;
/// Vehicles starting to teleport in the last step (simulation variable).
pub const VAR_TELEPORTING: u8 = 0x75;
/// Vehicles in a collision in the last step (simulation variable).
pub const VAR_COLLIDING: u8 = 0x80;
pub const CMD_SUB_VEHICLE: u8 = 0xd4;
pub const CMD_SUB_SIM: u8 = 0xdb;
/// Subscription end time meaning "the whole run".
pub const FOREVER: f64 = 1e12;

/// The TraCI operations of the three modes.
pub trait TraciLink {
    /// (API version, "SUMO x.y.z").
    fn version(&mut self) -> anyhow::Result<(i32, String)>;
    /// Road, lane position and speed every step (and fuel, CO2).
    fn subscribe_vehicle(&mut self, id: &str, emissions: bool) -> anyhow::Result<()>;
    /// Collision and teleport counters every step.
    fn subscribe_simulation(&mut self) -> anyhow::Result<()>;
    fn set_speed_mode(&mut self, id: &str, mode: i32) -> anyhow::Result<()>;
    /// Speed after the next step (sticky until changed).
    fn set_speed(&mut self, id: &str, v: f64) -> anyhow::Result<()>;
    /// Place the front bumper at `pos` on `lane`, effective at once.
    fn move_to(&mut self, id: &str, lane: &str, pos: f64) -> anyhow::Result<()>;
    /// One simulation step; false when SUMO ended the run.
    fn step(&mut self) -> anyhow::Result<bool>;
    /// Subscription values of the last step.
    fn vehicle(&self, id: &str) -> Option<VehState>;
    /// Road, lane position and speed now, by direct queries (for the
    /// state before the first subscription result arrives).
    fn query_vehicle(&mut self, id: &str) -> anyhow::Result<VehState>;
    fn counts(&self) -> SimCounts;
    fn close(&mut self) -> anyhow::Result<()>;
}
