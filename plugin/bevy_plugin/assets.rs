//! Rigs and scenarios as Bevy assets, with hot reload: [`RigAsset`] (`.urdf` with a
//! `<pneumatic_circuit>`) and [`ScenarioAsset`] (`.toml`), and [`TeleopRigSource`], an entity
//! that keeps a running rig in step with its asset.
//!
//! The loaders run the library's own validation ([`crate::rig::urdf::load_rig_str`],
//! [`crate::scenario::Scenario::from_str`]); a file that does not validate loads as an asset
//! holding its typed error, so a broken edit reaches the game instead of vanishing in the asset
//! server's log. When a source's asset is added or modified — by `AssetServer::reload`, or by
//! Bevy's file watcher (this crate's feature `hot_reload`, Bevy's `file_watcher`) — the rig is
//! spawned again from it (the old one despawned, the new one bound at the next fixed step); an
//! asset holding an error keeps the last good rig running and puts the error in
//! [`TeleopRigSource::error`].

use super::components::TeleopRig;
use super::spawn::{spawn_teleop_rig, TeleopRigSpec};
use crate::rig::urdf::{load_rig_str, RigDescription};
use crate::rig::RigError;
use crate::scenario::{Scenario, ScenarioError};
use bevy::asset::io::Reader;
use bevy::asset::{Asset, AssetApp, AssetEvent, AssetLoader, Assets, Handle, LoadContext};
use bevy::ecs::message::MessageReader;
use bevy::prelude::*;
use bevy::reflect::TypePath;

/// A rig file as an asset: its validated description, or why it did not validate.
#[derive(Asset, TypePath, Debug, Clone)]
pub struct RigAsset(pub Result<RigDescription, RigError>);

/// A scenario file as an asset: the validated scenario (rig, overrides, operator, obstacles), or
/// why it did not validate. Relative rig paths resolve against the file's folder on disk.
#[derive(Asset, TypePath, Debug)]
pub struct ScenarioAsset(pub Result<Box<Scenario>, ScenarioError>);

/// Why a file could not be read at all.
#[derive(Debug, thiserror::Error)]
pub enum TeleopAssetError {
    /// The asset reader failed.
    #[error("reading {path}: {source}")]
    Io {
        /// The asset path.
        path: String,
        /// What the reader said.
        #[source]
        source: std::io::Error,
    },
}

async fn read_text(
    reader: &mut dyn Reader,
    ctx: &LoadContext<'_>,
) -> Result<String, TeleopAssetError> {
    let mut bytes = Vec::new();
    reader
        .read_to_end(&mut bytes)
        .await
        .map_err(|source| TeleopAssetError::Io {
            path: ctx.path().to_string(),
            source,
        })?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// Loads `.urdf` rig files ([`RigAsset`]).
#[derive(Default, TypePath)]
pub struct RigAssetLoader;

impl AssetLoader for RigAssetLoader {
    type Asset = RigAsset;
    type Settings = ();
    type Error = TeleopAssetError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        _settings: &(),
        ctx: &mut LoadContext<'_>,
    ) -> Result<RigAsset, TeleopAssetError> {
        let text = read_text(reader, ctx).await?;
        Ok(RigAsset(load_rig_str(&text, &ctx.path().to_string())))
    }

    fn extensions(&self) -> &[&str] {
        &["urdf"]
    }
}

/// Loads `.toml` scenario files ([`ScenarioAsset`]).
#[derive(Default, TypePath)]
pub struct ScenarioAssetLoader;

impl AssetLoader for ScenarioAssetLoader {
    type Asset = ScenarioAsset;
    type Settings = ();
    type Error = TeleopAssetError;

    async fn load(
        &self,
        reader: &mut dyn Reader,
        _settings: &(),
        ctx: &mut LoadContext<'_>,
    ) -> Result<ScenarioAsset, TeleopAssetError> {
        let text = read_text(reader, ctx).await?;
        let path = ctx.path().path().to_path_buf();
        let base = bevy::asset::io::file::FileAssetReader::get_base_path()
            .join(path.parent().unwrap_or(std::path::Path::new("")));
        let label = ctx.path().to_string();
        Ok(ScenarioAsset(
            Scenario::from_str(&text, &label, &base).map(Box::new),
        ))
    }

    fn extensions(&self) -> &[&str] {
        &["toml"]
    }
}

/// Which asset a [`TeleopRigSource`] follows.
#[derive(Clone, Debug)]
pub enum RigSourceAsset {
    /// A rig file, spawned with the source's spec options.
    Rig(Handle<RigAsset>),
    /// A scenario's rig (its overrides, hand, channel, stepping; [`TeleopRigSpec::from_scenario`]).
    Scenario(Handle<ScenarioAsset>),
}

/// A running rig kept in step with its asset (module docs). Spawn it on an entity of its own;
/// the rig it spawns is [`Self::rig`].
#[derive(Component, Clone, Debug)]
pub struct TeleopRigSource {
    /// The asset followed.
    pub asset: RigSourceAsset,
    /// Spawn options for a rig file (transform, stepping, hand, groups; its `rig` and `circuit`
    /// come from the asset).
    pub options: Option<TeleopRigSpec>,
    /// The rig now running (its root entity), if any.
    pub rig: Option<Entity>,
    /// Why the latest version of the asset was not used (the last good rig keeps running).
    pub error: Option<String>,
    /// Versions spawned so far.
    pub generation: u64,
}

impl TeleopRigSource {
    /// A source following the rig file `handle`, spawned with `options` (default options if
    /// `None`).
    pub fn rig(handle: Handle<RigAsset>, options: Option<TeleopRigSpec>) -> Self {
        Self {
            asset: RigSourceAsset::Rig(handle),
            options,
            rig: None,
            error: None,
            generation: 0,
        }
    }

    /// A source following the scenario file `handle`.
    pub fn scenario(handle: Handle<ScenarioAsset>) -> Self {
        Self {
            asset: RigSourceAsset::Scenario(handle),
            options: None,
            rig: None,
            error: None,
            generation: 0,
        }
    }
}

/// Registers the asset types and loaders and the system that keeps sources in step
/// ([`follow_rig_sources`], in `Update`). Needs Bevy's `AssetPlugin`.
pub struct TeleopAssetsPlugin;

impl Plugin for TeleopAssetsPlugin {
    fn build(&self, app: &mut App) {
        app.init_asset::<RigAsset>()
            .init_asset::<ScenarioAsset>()
            .register_asset_loader(RigAssetLoader)
            .register_asset_loader(ScenarioAssetLoader)
            .add_systems(Update, follow_rig_sources);
    }
}

/// The spec of `source`'s asset version, or the error to report.
fn spec_of(
    source: &TeleopRigSource,
    rigs: &Assets<RigAsset>,
    scenarios: &Assets<ScenarioAsset>,
) -> Option<Result<TeleopRigSpec, String>> {
    match &source.asset {
        RigSourceAsset::Rig(h) => rigs.get(h).map(|a| match &a.0 {
            Ok(desc) => {
                let mut spec = source
                    .options
                    .clone()
                    .unwrap_or_else(|| TeleopRigSpec::new(desc.clone()));
                spec.circuit = desc.circuit.clone();
                spec.rig = desc.clone();
                Ok(spec)
            }
            Err(e) => Err(e.to_string()),
        }),
        RigSourceAsset::Scenario(h) => scenarios.get(h).map(|a| match &a.0 {
            Ok(s) => Ok(TeleopRigSpec::from_scenario(s)),
            Err(e) => Err(e.to_string()),
        }),
    }
}

/// Spawns the rig of every source whose asset has loaded, again when it is modified; keeps the running
/// rig and records the error when the new version does not validate or does not spawn.
pub fn follow_rig_sources(
    mut commands: Commands,
    mut rig_events: MessageReader<AssetEvent<RigAsset>>,
    mut scenario_events: MessageReader<AssetEvent<ScenarioAsset>>,
    rigs: Res<Assets<RigAsset>>,
    scenarios: Res<Assets<ScenarioAsset>>,
    mut sources: Query<&mut TeleopRigSource>,
    spawned: Query<&TeleopRig>,
) {
    let changed_rig: Vec<_> = rig_events
        .read()
        .filter_map(|e| match e {
            AssetEvent::Modified { id } => Some(*id),
            _ => None,
        })
        .collect();
    let changed_scenario: Vec<_> = scenario_events
        .read()
        .filter_map(|e| match e {
            AssetEvent::Modified { id } => Some(*id),
            _ => None,
        })
        .collect();
    for mut source in &mut sources {
        let changed = match &source.asset {
            RigSourceAsset::Rig(h) => changed_rig.contains(&h.id()),
            RigSourceAsset::Scenario(h) => changed_scenario.contains(&h.id()),
        };
        // The first version spawns once it is loaded; later ones when modified.
        if !changed && (source.rig.is_some() || source.error.is_some()) {
            continue;
        }
        let Some(spec) = spec_of(&source, &rigs, &scenarios) else {
            continue; // not loaded yet
        };
        let spec = match spec {
            Ok(spec) => spec,
            Err(e) => {
                log::error!("pneumatic_teleop: {e} (the running rig is kept)");
                source.error = Some(e);
                continue;
            }
        };
        match spawn_teleop_rig(&mut commands, &spec) {
            Ok(root) => {
                if let Some(old) = source.rig.replace(root) {
                    if let Ok(r) = spawned.get(old) {
                        for (_, e) in &r.links {
                            commands.entity(*e).despawn();
                        }
                    }
                    commands.entity(old).despawn();
                }
                source.error = None;
                source.generation += 1;
            }
            Err(e) => {
                log::error!("pneumatic_teleop: {e} (the running rig is kept)");
                source.error = Some(e.to_string());
            }
        }
    }
}
