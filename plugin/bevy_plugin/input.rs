//! Operator input from mouse, keyboard and gamepad ([`TeleopInputPlugin`]): a drag, a key or a
//! stick moves each channel's hand as [`TeleopInputMap`] maps it, and the plugin writes the
//! rigs' [`OperatorInput`] and [`ChannelInputs`] before the fixed steps read them.
//!
//! Per frame of length `Δt` \[s\], each binding `b` (one channel) accumulates a hand command
//! `d_b`:
//!
//! ```text
//! d_b += s_px·(δ·u_b)          while the drag button is held (δ: mouse motion [px], u_b: screen direction)
//! d_b += r_key·Δt·(k⁺ − k⁻)    while its keys are held
//! d_b += r_pad·a_b·Δt          for its gamepad axis a_b ∈ [−1, 1] outside the dead zone
//! ```
//!
//! In [`HandInputMode::Position`] `d_b` is a hand displacement \[m\] (`s_px` in m/px, `r_key`
//! and `r_pad` in m/s) from where the master was at binding; the rig gets
//! `HandPosition { x_h: x_0 + d_b, v_h: (d_b − d_b,prev)/Δt }`, felt through the hand
//! spring–damper. In [`HandInputMode::Force`] `d_b` is a muscle force \[N\] (`s_px` in N/px,
//! `r_key` and `r_pad` in N/s) on the hand mass: `HandForce { force: d_b }`. The release key
//! lets go of the handle (`Released`) and grips it again; the reset key returns the commands
//! to zero.
//!
//! The map is a resource a game can change at any time (bindings, scales, mode, keys). A real
//! gamepad needs Bevy's `bevy_gilrs` (this crate's feature `gamepad`; on Debian the system
//! packages `libudev-dev` and `pkg-config`); without it the plugin still reads [`Gamepad`]
//! entities, which is how tests drive it.

use super::components::*;
use bevy::input::gamepad::{Gamepad, GamepadAxis};
use bevy::input::keyboard::KeyCode;
use bevy::input::mouse::{AccumulatedMouseMotion, MouseButton};
use bevy::input::{ButtonInput, InputSystems};
use bevy::prelude::*;

/// What the operator's input commands.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Reflect)]
pub enum HandInputMode {
    /// The hand's position (through the hand spring–damper): `HandPosition`.
    #[default]
    Position,
    /// A muscle force on the hand mass: `HandForce`.
    Force,
}

/// One channel's binding.
#[derive(Clone, Debug, PartialEq, Reflect)]
pub struct ChannelBinding {
    /// The channel (`None`: the rig's driven channel).
    pub channel: Option<String>,
    /// Screen direction whose mouse motion moves this channel's hand along its master's +x
    /// (Bevy's mouse motion: +x right, +y down).
    pub screen: Vec2,
    /// Keys that move it along −x and +x.
    pub keys: [KeyCode; 2],
    /// Gamepad axis that moves it, if any.
    pub gamepad: Option<GamepadAxis>,
}

/// How input maps to each channel's hand (module docs). A resource; change it at any time.
#[derive(Resource, Clone, Debug, PartialEq, Reflect)]
pub struct TeleopInputMap {
    /// Hand position or hand force.
    pub mode: HandInputMode,
    /// The button that grips the handle for a drag.
    pub drag_button: MouseButton,
    /// Drag scale: m/px (position) or N/px (force).
    pub per_pixel: f64,
    /// Key rate: m/s (position) or N/s (force).
    pub key_rate: f64,
    /// Gamepad rate at full deflection: m/s (position) or N/s (force).
    pub gamepad_rate: f64,
    /// Gamepad dead zone (fraction of full deflection).
    pub dead_zone: f32,
    /// Lets go of the handle / grips it again.
    pub release_key: KeyCode,
    /// Returns every command to zero.
    pub reset_key: KeyCode,
    /// One binding per channel.
    pub bindings: Vec<ChannelBinding>,
}

impl Default for TeleopInputMap {
    /// The driven channel on horizontal drag, ←/→ and the left stick's x; 0.1 mm per pixel,
    /// 20 mm/s per key and at full stick.
    fn default() -> Self {
        Self {
            mode: HandInputMode::Position,
            drag_button: MouseButton::Left,
            per_pixel: 1e-4,
            key_rate: 0.02,
            gamepad_rate: 0.02,
            dead_zone: 0.1,
            release_key: KeyCode::Space,
            reset_key: KeyCode::KeyR,
            bindings: vec![ChannelBinding {
                channel: None,
                screen: Vec2::X,
                keys: [KeyCode::ArrowLeft, KeyCode::ArrowRight],
                gamepad: Some(GamepadAxis::LeftStickX),
            }],
        }
    }
}

impl TeleopInputMap {
    /// A planar x-y gantry (channels `x` and `y`): drag right moves x, drag up moves y; ←/→ and
    /// ↓/↑; the left stick.
    pub fn gantry_xy() -> Self {
        Self {
            bindings: vec![
                ChannelBinding {
                    channel: Some("x".into()),
                    screen: Vec2::X,
                    keys: [KeyCode::ArrowLeft, KeyCode::ArrowRight],
                    gamepad: Some(GamepadAxis::LeftStickX),
                },
                ChannelBinding {
                    channel: Some("y".into()),
                    screen: Vec2::NEG_Y,
                    keys: [KeyCode::ArrowDown, KeyCode::ArrowUp],
                    gamepad: Some(GamepadAxis::LeftStickY),
                },
            ],
            ..Self::default()
        }
    }
}

/// The input state of one rig: each binding's command (m or N, module docs) and whether the
/// handle is gripped. Inserted by the plugin on bound rigs.
#[derive(Component, Clone, Debug, Default, PartialEq, Reflect)]
pub struct HandControl {
    /// Command per binding of [`TeleopInputMap::bindings`].
    pub command: Vec<f64>,
    /// Whether the operator grips the handle.
    pub gripping: bool,
}

/// Mouse, keyboard and gamepad → [`OperatorInput`] and [`ChannelInputs`] of every bound rig,
/// in `PreUpdate` after Bevy's input systems (so the frame's fixed steps see this frame's
/// input). Needs Bevy's `InputPlugin` (in `DefaultPlugins`).
pub struct TeleopInputPlugin;

impl Plugin for TeleopInputPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<TeleopInputMap>()
            .register_type::<TeleopInputMap>()
            .register_type::<HandControl>()
            .add_systems(PreUpdate, apply_operator_input.after(InputSystems));
    }
}

/// The frame's input, summed over the sources, per binding (module docs).
fn frame_commands(
    map: &TeleopInputMap,
    dt: f64,
    mouse: Option<(&ButtonInput<MouseButton>, &AccumulatedMouseMotion)>,
    keys: Option<&ButtonInput<KeyCode>>,
    pads: &Query<&Gamepad>,
) -> Vec<f64> {
    map.bindings
        .iter()
        .map(|b| {
            let mut d = 0.0;
            if let Some((buttons, motion)) = mouse {
                if buttons.pressed(map.drag_button) {
                    d += map.per_pixel * motion.delta.dot(b.screen) as f64;
                }
            }
            if let Some(k) = keys {
                let dir = k.pressed(b.keys[1]) as i32 - k.pressed(b.keys[0]) as i32;
                d += map.key_rate * dt * dir as f64;
            }
            if let Some(axis) = b.gamepad {
                for pad in pads {
                    let a = pad.get(axis).unwrap_or(0.0);
                    if a.abs() > map.dead_zone {
                        d += map.gamepad_rate * a as f64 * dt;
                    }
                }
            }
            d
        })
        .collect()
}

/// Writes every bound rig's operator inputs from this frame's input (module docs).
#[allow(clippy::type_complexity)]
#[allow(clippy::too_many_arguments)] // the input sources and the rigs, each its own resource
pub fn apply_operator_input(
    mut commands: Commands,
    map: Res<TeleopInputMap>,
    time: Res<Time>,
    buttons: Option<Res<ButtonInput<MouseButton>>>,
    motion: Option<Res<AccumulatedMouseMotion>>,
    keys: Option<Res<ButtonInput<KeyCode>>>,
    pads: Query<&Gamepad>,
    mut rigs: Query<(
        Entity,
        &TeleopRig,
        &TeleopRigState,
        &mut OperatorInput,
        Option<&mut ChannelInputs>,
        Option<&mut HandControl>,
    )>,
) {
    let dt = time.delta_secs_f64();
    let mouse = buttons.as_deref().zip(motion.as_deref());
    let step = frame_commands(&map, dt, mouse, keys.as_deref(), &pads);
    let toggle = keys
        .as_deref()
        .is_some_and(|k| k.just_pressed(map.release_key));
    let reset = keys
        .as_deref()
        .is_some_and(|k| k.just_pressed(map.reset_key));
    for (entity, rig, state, mut input, mut others, control) in &mut rigs {
        let mut fresh = None;
        let control: &mut HandControl = match control {
            Some(c) => c.into_inner(),
            None => fresh.insert(HandControl {
                command: vec![0.0; map.bindings.len()],
                gripping: true,
            }),
        };
        control.command.resize(map.bindings.len(), 0.0);
        let before = control.command.clone();
        if reset {
            control.command.iter_mut().for_each(|c| *c = 0.0);
        }
        if toggle {
            control.gripping = !control.gripping;
        }
        for (c, d) in control.command.iter_mut().zip(&step) {
            *c += d;
        }
        for (k, b) in map.bindings.iter().enumerate() {
            let (cmd, prev) = (control.command[k], before[k]);
            // The binding's channel: the driven one, or one of the others (with its base).
            let (target, base): (&mut OperatorInput, f64) = match &b.channel {
                Some(n) if *n != rig.channel.name => {
                    let Some(i) = rig.others.iter().position(|c| c.name == *n) else {
                        continue;
                    };
                    let Some(slot) = others.as_deref_mut().and_then(|o| o.get_mut(n)) else {
                        continue;
                    };
                    (slot, state.others.get(i).map_or(0.0, |o| o.x_initial))
                }
                _ => (&mut *input, state.operator.x_initial),
            };
            *target = match (control.gripping, map.mode) {
                (false, _) => OperatorInput::Released,
                (true, HandInputMode::Position) => OperatorInput::HandPosition {
                    x_h: base + cmd,
                    v_h: if dt > 0.0 { (cmd - prev) / dt } else { 0.0 },
                },
                (true, HandInputMode::Force) => OperatorInput::HandForce { force: cmd },
            };
        }
        if let Some(f) = fresh {
            commands.entity(entity).insert(f);
        }
    }
}
