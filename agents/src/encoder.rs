//! The visual-spatial encoder (eq. 3) shared by the navigation agents: RGB-D as four channels →
//! CNN backbone → 2-layer MLP, concatenated with an embedding of pose, previous action, goal and
//! the proximity alert c_t, and with the obstacle tracks' set encoding e_t ([`crate::tracks`]),
//! → GRU. The GRU state `h_t` is the latent `z_t` the world models consume. With `alert: false`
//! and `tracks.enabled: false` it is the encoder of eq. 3 alone, parameter for parameter.

use burn::module::Param;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Initializer, Linear, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::relu;
use burn::tensor::module::max_pool2d;
use burn::tensor::ops::MaxPoolOptions;
use hwmrl_envs::{ObsBatch, ObsSpace};
use serde::{Deserialize, Serialize};

use crate::activation::{tanh, Nonlinearity};
use crate::conv::conv_layer;
use crate::gru::GruCell;
use crate::init::{linear, HIDDEN_GAIN};
use crate::mlp::MAX_WIDTH;
use crate::tensor::field_tensor;
use crate::tracks::{TrackEncoder, TracksConfig, TRACK_LEN};
use hwmrl_envs::check::{within, Invalid};

/// Which CNN turns the RGB-D image into features.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backbone {
    /// Three strided 3×3 convolutions: cheap enough for 2 CPU cores at 32–64 px.
    #[default]
    SmallCnn,
    /// ResNet-18's stem and first two stages of BasicBlocks (no batch norm: PPO minibatches
    /// are sequences of one env, whose statistics would leak across time).
    Resnet18Trunc,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EncoderConfig {
    pub backbone: Backbone,
    /// Width of the MLP after the CNN.
    pub mlp: usize,
    /// Width of the pose / previous-action / goal embedding.
    pub embed: usize,
    /// GRU state size (the latent `z_t`).
    pub hidden: usize,
    /// Embed the proximity alert c_t with pose, previous action and goal.
    pub alert: bool,
    /// The obstacle tracks' set encoder (e_t).
    pub tracks: TracksConfig,
}

impl Default for EncoderConfig {
    fn default() -> Self {
        Self {
            backbone: Backbone::SmallCnn,
            mlp: 256,
            embed: 32,
            hidden: 256,
            alert: true,
            tracks: TracksConfig::default(),
        }
    }
}

impl EncoderConfig {
    /// Range checks; keys relative to the section holding the encoder.
    pub fn validate(&self) -> Result<(), Invalid> {
        within("mlp", self.mlp, 1, MAX_WIDTH)?;
        within("embed", self.embed, 1, MAX_WIDTH)?;
        within("hidden", self.hidden, 1, MAX_WIDTH)?;
        self.tracks.validate().map_err(|e| e.under("tracks"))
    }
}

/// Why an observation space does not fit the encoder.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EncoderError {
    #[error("observation field `{0}` is missing")]
    Missing(&'static str),
    #[error("observation field `{0}` has shape {1:?}, expected {2}")]
    Shape(&'static str, Vec<usize>, &'static str),
    /// A field only an optional input reads: `key` (relative to the encoder section) names the
    /// switch.
    #[error("observation field `{field}` is missing: switch it on in `env.nav.observations` or set `{key}: false`")]
    Optional {
        field: &'static str,
        key: &'static str,
    },
}

impl EncoderError {
    /// The encoder key to blame, relative to the encoder section (`None`: the env's spaces).
    pub fn key(&self) -> Option<&'static str> {
        match self {
            EncoderError::Optional { key, .. } => Some(key),
            EncoderError::Shape("obstacles", ..) => Some("tracks.enabled"),
            _ => None,
        }
    }
}

/// Indices of the fields the encoder reads, looked up by name.
#[derive(Clone, Debug, PartialEq)]
pub struct ObsFields {
    pub rgb: usize,
    pub depth: usize,
    pub pose: usize,
    pub prev_action: usize,
    pub goal: usize,
    /// c_t, when the encoder reads it.
    pub alert: Option<usize>,
    /// The tracks and their number of slots, when the encoder reads them.
    pub tracks: Option<(usize, usize)>,
    pub height: usize,
    pub width: usize,
}

impl ObsFields {
    pub fn find(cfg: &EncoderConfig, space: &ObsSpace) -> Result<Self, EncoderError> {
        let idx = |n: &'static str| space.index_of(n).ok_or(EncoderError::Missing(n));
        let rgb = idx("rgb")?;
        let shape = space.fields[rgb].shape.clone();
        if shape.len() != 3 || shape[0] != 3 {
            return Err(EncoderError::Shape("rgb", shape, "[3, H, W]"));
        }
        let depth = idx("depth")?;
        if space.fields[depth].shape != [1, shape[1], shape[2]] {
            let s = space.fields[depth].shape.clone();
            return Err(EncoderError::Shape("depth", s, "[1, H, W] like rgb"));
        }
        let optional = |on: bool, field: &'static str, key: &'static str| match on {
            false => Ok(None),
            true => space
                .index_of(field)
                .map(Some)
                .ok_or(EncoderError::Optional { field, key }),
        };
        let alert = optional(cfg.alert, "alert", "alert")?;
        let tracks = match optional(cfg.tracks.enabled, "obstacles", "tracks.enabled")? {
            Some(i) => match space.fields[i].shape[..] {
                [k, TRACK_LEN] if k > 0 => Some((i, k)),
                _ => {
                    let s = space.fields[i].shape.clone();
                    return Err(EncoderError::Shape("obstacles", s, "[k, 5] with k >= 1"));
                }
            },
            None => None,
        };
        Ok(Self {
            rgb,
            depth,
            pose: idx("pose")?,
            prev_action: idx("prev_action")?,
            goal: idx("goal")?,
            alert,
            tracks,
            height: shape[1],
            width: shape[2],
        })
    }

    /// The fields the state embedding reads: pose, previous action, goal (and c_t).
    fn embedded(&self) -> Vec<usize> {
        let mut fields = vec![self.pose, self.prev_action, self.goal];
        fields.extend(self.alert);
        fields
    }
}

/// A padded convolution with orthogonal weights and zero bias (init.rs's rule for layers).
fn conv(c_in: usize, c_out: usize, k: usize, stride: usize, device: &Device) -> Conv2d {
    let mut c = Conv2dConfig::new([c_in, c_out], [k, k])
        .with_stride([stride, stride])
        .with_padding(PaddingConfig2d::Explicit(k / 2, k / 2, k / 2, k / 2))
        .with_bias(false)
        .with_initializer(Initializer::Orthogonal { gain: HIDDEN_GAIN })
        .init(device);
    c.bias = Some(Param::from_tensor(Tensor::zeros([c_out], device)));
    c
}

/// Output side of a padded `k`-kernel convolution with `stride`.
fn out_side(side: usize, k: usize, stride: usize) -> usize {
    (side + 2 * (k / 2) - k) / stride + 1
}

/// A ResNet BasicBlock: two 3×3 convolutions with a (projected when shapes change) skip.
#[derive(Module, Debug)]
pub struct BasicBlock {
    conv1: Conv2d,
    conv2: Conv2d,
    skip: Option<Conv2d>,
}

impl BasicBlock {
    fn new(c_in: usize, c_out: usize, stride: usize, device: &Device) -> Self {
        let skip = (stride != 1 || c_in != c_out).then(|| {
            Conv2dConfig::new([c_in, c_out], [1, 1])
                .with_stride([stride, stride])
                .init(device)
        });
        Self {
            conv1: conv(c_in, c_out, 3, stride, device),
            conv2: conv(c_out, c_out, 3, 1, device),
            skip,
        }
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let y = conv_layer(&self.conv1, x.clone(), Nonlinearity::Relu);
        let y = conv_layer(&self.conv2, y, Nonlinearity::Identity);
        let s = match &self.skip {
            Some(c) => conv_layer(c, x, Nonlinearity::Identity),
            None => x,
        };
        relu(y + s)
    }
}

/// The CNN: a list of strided convs (small) or a stem conv followed by BasicBlocks (ResNet).
#[derive(Module, Debug)]
pub struct Cnn {
    convs: Vec<Conv2d>,
    blocks: Vec<BasicBlock>,
    /// ResNet's 3×3 / 2 max-pool between the stem and the blocks.
    #[module(skip)]
    pool: bool,
}

impl Cnn {
    /// The CNN and its flattened output size for `h`×`w` inputs.
    pub fn new(backbone: Backbone, h: usize, w: usize, device: &Device) -> (Self, usize) {
        match backbone {
            Backbone::SmallCnn => {
                let chans = [(4, 16), (16, 32), (32, 32)];
                let convs = chans
                    .iter()
                    .map(|&(a, b)| conv(a, b, 3, 2, device))
                    .collect();
                let side = |s: usize| (0..3).fold(s, |s, _| out_side(s, 3, 2));
                let cnn = Self {
                    convs,
                    blocks: Vec::new(),
                    pool: false,
                };
                (cnn, 32 * side(h) * side(w))
            }
            Backbone::Resnet18Trunc => {
                // Stem: 7×7/2 conv and 3×3/2 max-pool, then stage 1 at /4 and stage 2 at /8, as
                // in ResNet-18 (128² in: 128 × 16 × 16 out).
                let convs = vec![conv(4, 64, 7, 2, device)];
                let blocks = vec![
                    BasicBlock::new(64, 64, 1, device),
                    BasicBlock::new(64, 64, 1, device),
                    BasicBlock::new(64, 128, 2, device),
                    BasicBlock::new(128, 128, 1, device),
                ];
                let side = |s: usize| out_side(out_side(out_side(s, 7, 2), 3, 2), 3, 2);
                let cnn = Self {
                    convs,
                    blocks,
                    pool: true,
                };
                (cnn, 128 * side(h) * side(w))
            }
        }
    }

    /// The flattened features of `x` [batch, 4, h, w].
    pub fn forward(&self, mut x: Tensor<4>) -> Tensor<2> {
        for c in &self.convs {
            x = conv_layer(c, x, Nonlinearity::Relu);
        }
        if self.pool {
            let mut pool = MaxPoolOptions::new([3, 3]);
            pool.stride = [2, 2];
            pool.padding = [(1, 1), (1, 1)];
            x = max_pool2d(x, pool);
        }
        for b in &self.blocks {
            x = b.forward(x);
        }
        x.flatten(1, 3)
    }
}

/// Eq. 3: `x_t` = [MLP(CNN(rgb-d)), embed(pose, a_{t-1}, goal)], `h_t` = GRU(x_t, h_{t-1}).
#[derive(Module, Debug)]
pub struct Encoder {
    cnn: Cnn,
    mlp1: Linear,
    mlp2: Linear,
    embed: Linear,
    pub cell: GruCell,
    /// After the other parts, so that without it the seeded draws are those of eq. 3 alone.
    pub tracks: Option<TrackEncoder>,
    #[module(skip)]
    fields: ObsFields,
}

impl Encoder {
    pub fn new(cfg: &EncoderConfig, obs: &ObsSpace, device: &Device) -> Result<Self, EncoderError> {
        let fields = ObsFields::find(cfg, obs)?;
        let (cnn, flat) = Cnn::new(cfg.backbone, fields.height, fields.width, device);
        let d_embed = fields.embedded().iter().map(|&i| obs.fields[i].len()).sum();
        let d_tracks = match fields.tracks {
            Some(_) => cfg.tracks.hidden,
            None => 0,
        };
        Ok(Self {
            cnn,
            mlp1: linear(flat, cfg.mlp, HIDDEN_GAIN, device),
            mlp2: linear(cfg.mlp, cfg.mlp, HIDDEN_GAIN, device),
            embed: linear(d_embed, cfg.embed, HIDDEN_GAIN, device),
            cell: GruCell::new(cfg.mlp + cfg.embed + d_tracks, cfg.hidden, device),
            tracks: fields
                .tracks
                .map(|(_, k)| TrackEncoder::new(k, cfg.tracks.hidden, device)),
            fields,
        })
    }

    pub fn hidden(&self) -> usize {
        self.cell.size()
    }

    pub fn fields(&self) -> &ObsFields {
        &self.fields
    }

    /// The visual features (MLP output) `[rows, mlp]`; the semantic head reads these.
    pub fn visual(&self, obs: &ObsBatch, device: &Device) -> Tensor<2> {
        let f = &self.fields;
        let rgb = field_tensor(obs, f.rgb, 1.0 / 255.0, device);
        let depth = field_tensor(obs, f.depth, 1.0 / 65535.0, device);
        let img = Tensor::cat(vec![rgb, depth], 1).reshape([obs.batch, 4, f.height, f.width]);
        let x = self.cnn.forward(img);
        relu(self.mlp2.forward(relu(self.mlp1.forward(x))))
    }

    /// e_t `[rows, tracks.hidden]`, when the encoder reads the tracks.
    pub fn track_state(&self, obs: &ObsBatch, device: &Device) -> Option<Tensor<2>> {
        let (enc, (i, _)) = (self.tracks.as_ref()?, self.fields.tracks?);
        Some(enc.forward(field_tensor(obs, i, 1.0, device)))
    }

    /// The GRU input `x_t` given the visual features: [visual, embed(pose, a, g, c), e_t].
    pub fn step_input(&self, visual: Tensor<2>, obs: &ObsBatch, device: &Device) -> Tensor<2> {
        let state = Tensor::cat(
            self.fields
                .embedded()
                .iter()
                .map(|&i| field_tensor(obs, i, 1.0, device))
                .collect(),
            1,
        );
        let mut parts = vec![visual, tanh(self.embed.forward(state))];
        parts.extend(self.track_state(obs, device));
        Tensor::cat(parts, 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ResNet-18's strides: the stem and max-pool bring 128² to 32², stage 2 to 16².
    #[test]
    fn the_resnet_trunk_ends_at_an_eighth_of_the_input() {
        let _rng = crate::init::unseeded_draws();
        let device = Device::flex();
        let (cnn, flat) = Cnn::new(Backbone::Resnet18Trunc, 128, 128, &device);
        assert_eq!(flat, 128 * 16 * 16);
        let out = cnn.forward(Tensor::zeros([1, 4, 128, 128], &device));
        assert_eq!(out.dims(), [1, flat]);
        let (cnn, flat) = Cnn::new(Backbone::SmallCnn, 32, 32, &device);
        assert_eq!(flat, 32 * 4 * 4);
        assert_eq!(
            cnn.forward(Tensor::zeros([2, 4, 32, 32], &device)).dims(),
            [2, flat]
        );
    }
}
