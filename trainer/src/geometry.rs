//! The implicit geometry encoder after ConvONet / GIGA: the TSDF (40^3) to
//! per-voxel features, averaged onto three planes (xy, xz, yz) of 40x40 with
//! 32 channels, refined by one 2D UNet (depth 3, 32 start filters) shared by
//! the planes; a point's feature v_p is the bilinear sample of each plane at
//! its projection, concatenated (96-d).
//!
//! Planes are computed once per task of a batch and gathered per sample:
//! a batch's samples share few observations.

use tch::nn::{self, Module};
use tch::{Device, Kind, Tensor};

/// Feature channels per plane (the public code: 32).
pub const PLANE_CHANNELS: i64 = 32;
/// The point feature's size (3 planes x 32).
pub const POINT_FEATURE_DIM: i64 = 3 * PLANE_CHANNELS;

fn conv3x3(p: nn::Path, i: i64, o: i64) -> nn::Conv2D {
    nn::conv2d(
        p,
        i,
        o,
        3,
        nn::ConvConfig {
            padding: 1,
            ..Default::default()
        },
    )
}

/// Two 3x3 convs with ReLU.
#[derive(Debug)]
struct DoubleConv(nn::Conv2D, nn::Conv2D);

impl DoubleConv {
    fn new(p: &nn::Path, i: i64, o: i64) -> Self {
        Self(conv3x3(p / "a", i, o), conv3x3(p / "b", o, o))
    }
    fn forward(&self, x: &Tensor) -> Tensor {
        self.1.forward(&self.0.forward(x).relu()).relu()
    }
}

/// A 2D UNet of `depth` levels starting at `filters` channels, mapping
/// `channels` to `channels` at the same size.
#[derive(Debug)]
pub struct UNet2d {
    down: Vec<DoubleConv>,
    up: Vec<(nn::ConvTranspose2D, DoubleConv)>,
    out: nn::Conv2D,
}

impl UNet2d {
    /// A UNet under `p`.
    pub fn new(p: &nn::Path, channels: i64, filters: i64, depth: usize) -> Self {
        let mut down = Vec::with_capacity(depth);
        let mut c_in = channels;
        for level in 0..depth {
            let c_out = filters << level;
            down.push(DoubleConv::new(&(p / "down" / level), c_in, c_out));
            c_in = c_out;
        }
        let mut up = Vec::with_capacity(depth.saturating_sub(1));
        for level in (0..depth.saturating_sub(1)).rev() {
            let c_out = filters << level;
            let t = nn::conv_transpose2d(
                p / "up" / level / "t",
                c_in,
                c_out,
                2,
                nn::ConvTransposeConfig {
                    stride: 2,
                    ..Default::default()
                },
            );
            up.push((
                t,
                DoubleConv::new(&(p / "up" / level / "c"), 2 * c_out, c_out),
            ));
            c_in = c_out;
        }
        let out = nn::conv2d(p / "out", c_in, channels, 1, Default::default());
        Self { down, up, out }
    }

    /// `[N, C, H, W]` -> `[N, C, H, W]` (H, W divisible by 2^(depth-1)).
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let mut skips = Vec::with_capacity(self.down.len());
        let mut h = x.shallow_clone();
        for (i, d) in self.down.iter().enumerate() {
            if i > 0 {
                h = h.max_pool2d([2, 2], [2, 2], [0, 0], [1, 1], false);
            }
            h = d.forward(&h);
            skips.push(h.shallow_clone());
        }
        skips.pop();
        for (t, c) in &self.up {
            let skip = skips.pop().unwrap_or_else(|| h.shallow_clone());
            h = t.forward(&h);
            h = c.forward(&Tensor::cat(&[h, skip], 1));
        }
        self.out.forward(&h)
    }
}

/// TSDF -> three feature planes -> v_p.
#[derive(Debug)]
pub struct TriPlaneEncoder {
    voxel_a: nn::Conv3D,
    voxel_b: nn::Conv3D,
    unet: UNet2d,
}

impl TriPlaneEncoder {
    /// The encoder under `p`.
    pub fn new(p: &nn::Path) -> Self {
        let c3 = |name: &str, i: i64, o: i64, k: i64| {
            nn::conv3d(
                p / name,
                i,
                o,
                k,
                nn::ConvConfig {
                    padding: k / 2,
                    ..Default::default()
                },
            )
        };
        Self {
            voxel_a: c3("voxel_a", 1, 16, 3),
            voxel_b: c3("voxel_b", 16, PLANE_CHANNELS, 1),
            unet: UNet2d::new(&(p / "unet"), PLANE_CHANNELS, 32, 3),
        }
    }

    /// `[T, R, R, R]` TSDF values as the camera crate stores them (x
    /// fastest: index `x + R * (y + R * z)`, so the dims are z, y, x) ->
    /// planes `[T, 3, C, R, R]`: xy (rows y, columns x), xz (rows z,
    /// columns x), yz (rows z, columns y).
    pub fn planes(&self, tsdf: &Tensor) -> Tensor {
        let x = tsdf.unsqueeze(1);
        let f = self
            .voxel_b
            .forward(&self.voxel_a.forward(&x).relu())
            .relu();
        // f: [T, C, Z, Y, X]; average out the axis each plane does not span.
        let xy = f.mean_dim([2i64].as_slice(), false, Kind::Float);
        let xz = f.mean_dim([3i64].as_slice(), false, Kind::Float);
        let yz = f.mean_dim([4i64].as_slice(), false, Kind::Float);
        let (t, c, r) = (xy.size()[0], xy.size()[1], xy.size()[2]);
        let stacked = Tensor::stack(&[xy, xz, yz], 1).view([t * 3, c, r, r]);
        self.unet.forward(&stacked).view([t, 3, c, r, r])
    }

    /// Point features `[B, 96]` for points `[B, 3]` given in grid units
    /// scaled to [-1, 1] per axis (see [`to_grid_coords`]); `planes` are
    /// per task and `task_index` `[B]` picks each point's task.
    ///
    /// Without gradients (inference, validation), each task's planes are
    /// sampled once at all of its points. Copying the planes for every
    /// point instead (`index_select`, then one point per copy) made a
    /// `[B, 3, C, R, R]` tensor, 140 to 640 MB for the evaluation's every
    /// visible point of an observation, freshly mapped and zeroed by the
    /// kernel each time: a fifth of the evaluation's CPU time. The features
    /// are the same bit for bit (tested). Training keeps the copies: their
    /// gradient sums each texel's contributions in the points' order, and
    /// grid_sample's backward over many points sums them corner by corner,
    /// another order, so the trained weights would change (tried: the
    /// tri-plane run's first-epoch loss moved from 10.871 to 10.934).
    pub fn point_features(planes: &Tensor, task_index: &Tensor, grid: &Tensor) -> Tensor {
        if planes.requires_grad() || grid.dim() != 2 {
            let per_sample = planes.index_select(0, task_index);
            return Self::sample(&per_sample, grid);
        }
        let device = grid.device();
        let tasks = planes.size()[0] as usize;
        let mut out = Tensor::zeros([grid.size()[0], POINT_FEATURE_DIM], (Kind::Float, device));
        for (t, mine) in rows_of_each_task(task_index, tasks).iter().enumerate() {
            if mine.is_empty() {
                continue;
            }
            let idx = Tensor::from_slice(mine).to_device(device);
            let points = grid.index_select(0, &idx).unsqueeze(0);
            let f = Self::sample(&planes.narrow(0, t as i64, 1), &points).squeeze_dim(0);
            out = out.index_copy(0, &idx, &f);
        }
        out
    }

    /// Like [`Self::point_features`] with planes already per row: planes
    /// `[B, 3, C, R, R]`, points `[B, N, 3]` -> `[B, N, 96]`, or points
    /// `[B, 3]` -> `[B, 96]`.
    pub fn sample(planes: &Tensor, grid: &Tensor) -> Tensor {
        let single = grid.dim() == 2;
        let g = if single {
            grid.unsqueeze(1)
        } else {
            grid.shallow_clone()
        };
        let (b, n) = (g.size()[0], g.size()[1]);
        let coord = |i: i64| g.select(2, i);
        // grid_sample takes (u, v) = (column, row); coords are (x, y, z).
        let uv =
            |row: i64, col: i64| Tensor::stack(&[coord(col), coord(row)], 2).view([b, 1, n, 2]);
        let planes_uv = [uv(1, 0), uv(2, 0), uv(2, 1)];
        let feats: Vec<Tensor> = planes_uv
            .iter()
            .enumerate()
            .map(|(k, uv)| {
                planes
                    .select(1, k as i64)
                    .grid_sampler(uv, 0, 1, true)
                    .view([b, -1, n])
                    .transpose(1, 2)
            })
            .collect();
        let out = Tensor::cat(&feats, 2);
        if single { out.squeeze_dim(1) } else { out }
    }
}

/// The rows of `task_index` (`[B]`, each row's task) that belong to each of
/// `tasks` tasks, in row order.
pub fn rows_of_each_task(task_index: &Tensor, tasks: usize) -> Vec<Vec<i64>> {
    let rows: Vec<i64> =
        Vec::<i64>::try_from(task_index.to_device(Device::Cpu)).unwrap_or_default();
    let mut out = vec![Vec::new(); tasks];
    for (i, &t) in rows.iter().enumerate() {
        if let Some(mine) = usize::try_from(t).ok().and_then(|t| out.get_mut(t)) {
            mine.push(i as i64);
        }
    }
    out
}

/// World points `[B, 3]` (or `[B, N, 3]`) to [-1, 1] grid coordinates given
/// each row's grid origin `[B, 3]` and voxel size `[B]` for `resolution`
/// voxels per side (voxel centres at -1 and 1: align_corners).
pub fn to_grid_coords(points: &Tensor, origin: &Tensor, voxel: &Tensor, resolution: i64) -> Tensor {
    let (o, v) = if points.dim() == 3 {
        (origin.unsqueeze(1), voxel.view([-1, 1, 1]))
    } else {
        (origin.shallow_clone(), voxel.view([-1, 1]))
    };
    let idx = (points - o) / v - 0.5;
    idx / ((resolution - 1) as f64 / 2.0) - 1.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The per-point copies the features were once sampled from.
    fn copied(planes: &Tensor, index: &Tensor, grid: &Tensor) -> Tensor {
        TriPlaneEncoder::sample(&planes.index_select(0, index), grid)
    }

    #[test]
    fn one_tasks_points_sampled_at_once_equal_the_per_point_copies() {
        tch::manual_seed(7);
        let planes = Tensor::randn([1, 3, 32, 40, 40], (Kind::Float, Device::Cpu));
        // 1,001 points (no multiple of a vector's width), some outside the
        // grid (zero padding).
        let grid = Tensor::rand([1001, 3], (Kind::Float, Device::Cpu)) * 2.4 - 1.2;
        let index = Tensor::zeros([1001], (Kind::Int64, Device::Cpu));
        let at_once = TriPlaneEncoder::point_features(&planes, &index, &grid);
        assert_eq!(at_once.size(), vec![1001, 96]);
        assert!(
            at_once.equal(&copied(&planes, &index, &grid)),
            "the two paths differ"
        );
    }

    /// A validation batch: 64 points of 8 tasks, interleaved, two of them
    /// on one point.
    #[test]
    fn a_batchs_features_equal_the_per_point_copies() {
        tch::manual_seed(8);
        let planes = Tensor::randn([8, 3, 32, 40, 40], (Kind::Float, Device::Cpu));
        let grid = Tensor::rand([64, 3], (Kind::Float, Device::Cpu)) * 2.4 - 1.2;
        grid.narrow(0, 0, 4).copy_(&grid.narrow(0, 8, 4));
        let index = Tensor::from_slice(&(0..64).map(|i| (i * 5) % 8).collect::<Vec<i64>>());
        let grouped = TriPlaneEncoder::point_features(&planes, &index, &grid);
        assert_eq!(grouped.size(), vec![64, 96]);
        assert!(
            grouped.equal(&copied(&planes, &index, &grid)),
            "the two paths differ"
        );
    }

    /// Training (the planes need a gradient) takes the copies.
    #[test]
    fn with_gradients_the_features_are_the_copies_own() {
        tch::manual_seed(9);
        let planes =
            Tensor::randn([2, 3, 32, 40, 40], (Kind::Float, Device::Cpu)).set_requires_grad(true);
        let grid = Tensor::rand([16, 3], (Kind::Float, Device::Cpu)) * 2.0 - 1.0;
        let index = Tensor::from_slice(&(0..16).map(|i| i % 2).collect::<Vec<i64>>());
        let features = TriPlaneEncoder::point_features(&planes, &index, &grid);
        assert!(features.requires_grad());
        assert!(features.equal(&copied(&planes, &index, &grid)));
    }
}
