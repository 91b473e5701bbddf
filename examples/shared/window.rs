//! What the two windowed examples share: the window, the light, the HUD text and the
//! `--screenshot PATH --frames N` mode (a PNG of frame N through Bevy's screenshot API, then
//! exit). Included by `bevy_teleop.rs` and `bevy_gantry.rs` with `#[path]`.

use bevy::prelude::*;
use bevy::render::view::screenshot::{save_to_disk, Screenshot};
use std::path::PathBuf;

/// Screenshot mode: which frame to save where.
#[derive(Resource)]
pub struct ShotPlan {
    path: PathBuf,
    frames: u32,
    frame: u32,
    requested: bool,
    done_frames: u32,
}

/// `--screenshot PATH [--frames N]` from the command line (`default_frames` without `--frames`).
pub fn shot_plan(default_frames: u32) -> Option<ShotPlan> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |k: &str| {
        args.iter()
            .position(|a| a == k)
            .and_then(|i| args.get(i + 1).cloned())
    };
    arg("--screenshot").map(|p| ShotPlan {
        path: PathBuf::from(p),
        frames: arg("--frames")
            .and_then(|f| f.parse().ok())
            .unwrap_or(default_frames),
        frame: 0,
        requested: false,
        done_frames: 0,
    })
}

/// Bevy's default plugins with a 1280 × 720 window titled `title`.
pub fn window_plugins(title: &str) -> bevy::app::PluginGroupBuilder {
    DefaultPlugins.set(WindowPlugin {
        primary_window: Some(Window {
            title: title.into(),
            resolution: (1280, 720).into(),
            ..default()
        }),
        ..default()
    })
}

/// The HUD's text node.
#[derive(Component)]
pub struct HudText;

/// A directional light, the ambient light, and the HUD text in the top-left corner.
pub fn spawn_light_and_hud(commands: &mut Commands) {
    commands.spawn((
        DirectionalLight {
            illuminance: 8000.0,
            shadow_maps_enabled: false,
            ..default()
        },
        Transform::from_xyz(1.0, 3.0, 2.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    commands.insert_resource(GlobalAmbientLight {
        brightness: 400.0,
        ..default()
    });
    commands.spawn((
        HudText,
        Text::new(""),
        TextFont {
            font_size: FontSize::Px(17.0),
            ..default()
        },
        TextColor(Color::srgb(0.92, 0.92, 0.92)),
        Node {
            position_type: PositionType::Absolute,
            top: Val::Px(12.0),
            left: Val::Px(12.0),
            ..default()
        },
    ));
}

/// Screenshot mode: request a screenshot at frame N, exit once the file exists.
pub fn screenshot(
    mut commands: Commands,
    mut plan: ResMut<ShotPlan>,
    mut exit: MessageWriter<AppExit>,
) {
    plan.frame += 1;
    if plan.frame == plan.frames && !plan.requested {
        plan.requested = true;
        commands
            .spawn(Screenshot::primary_window())
            .observe(save_to_disk(plan.path.clone()));
    }
    if plan.requested && plan.path.exists() {
        // The observer writes the whole file at once; leave a few frames all the same.
        plan.done_frames += 1;
        if plan.done_frames > 3 {
            exit.write(AppExit::Success);
        }
    }
    if plan.frame > plan.frames + 600 {
        eprintln!("screenshot was not written");
        exit.write(AppExit::error());
    }
}
