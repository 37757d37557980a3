//! ActAIM's point features (the paper's ActAIM-PN++ ablation): a PointNet++
//! set-abstraction encoder on the task's point cloud instead of the
//! tri-plane TSDF encoder.
//! Two SA levels (farthest-point centroids, k-nearest grouping, shared MLP,
//! max pool), then a query point's feature by inverse-distance interpolation
//! from its 3 nearest centroids of each level, projected to 96-d like v_p.

use tch::nn::{self, Module};
use tch::{Kind, Tensor};

use crate::geometry::POINT_FEATURE_DIM;

/// Points kept per cloud before the first level.
pub const CLOUD_POINTS: i64 = 512;
const LEVELS: [(i64, i64); 2] = [(128, 16), (32, 8)];

fn mlp(p: &nn::Path, dims: &[i64]) -> nn::Sequential {
    let mut s = nn::seq();
    for (i, w) in dims.windows(2).enumerate() {
        s = s.add(nn::linear(p / i, w[0], w[1], Default::default()));
        s = s.add_fn(Tensor::relu);
    }
    s
}

/// Farthest-point sampling: `m` indices of `[N, 3]` points, starting at 0.
fn farthest_points(xyz: &Tensor, m: i64) -> Tensor {
    let n = xyz.size()[0];
    let m = m.min(n);
    let mut chosen = Vec::with_capacity(m as usize);
    let mut dist = Tensor::full([n], f64::INFINITY, (Kind::Float, xyz.device()));
    let mut last = 0i64;
    for _ in 0..m {
        chosen.push(last);
        let d =
            (xyz - xyz.get(last))
                .square()
                .sum_dim_intlist([1i64].as_slice(), false, Kind::Float);
        dist = dist.minimum(&d);
        last = dist.argmax(0, false).int64_value(&[]);
    }
    Tensor::from_slice(&chosen).to_device(xyz.device())
}

/// The PointNet++ encoder.
#[derive(Debug)]
pub struct PointNetEncoder {
    sa1: nn::Sequential,
    sa2: nn::Sequential,
    project: nn::Linear,
}

/// One cloud's centroids and features of both levels.
#[derive(Debug)]
pub struct CloudFeatures {
    levels: Vec<(Tensor, Tensor)>,
}

impl PointNetEncoder {
    /// The encoder under `p`.
    pub fn new(p: &nn::Path) -> Self {
        Self {
            sa1: mlp(&(p / "sa1"), &[3, 32, 64]),
            sa2: mlp(&(p / "sa2"), &[3 + 64, 96, 128]),
            project: nn::linear(
                p / "project",
                64 + 128,
                POINT_FEATURE_DIM,
                Default::default(),
            ),
        }
    }

    /// Encodes one cloud `[N, 3]` (world, m).
    pub fn encode(&self, cloud: &Tensor) -> CloudFeatures {
        let n = cloud.size()[0];
        let xyz = if n > CLOUD_POINTS {
            // An even stride over the cloud: deterministic and spread out.
            let idx: Vec<i64> = (0..CLOUD_POINTS).map(|i| i * n / CLOUD_POINTS).collect();
            cloud.index_select(0, &Tensor::from_slice(&idx).to_device(cloud.device()))
        } else {
            cloud.shallow_clone()
        };
        let mut levels = Vec::with_capacity(2);
        let mut points = xyz;
        let mut feats: Option<Tensor> = None;
        for (level, (m, k)) in LEVELS.iter().enumerate() {
            let centres_idx = farthest_points(&points, *m);
            let centres = points.index_select(0, &centres_idx);
            let k = (*k).min(points.size()[0]);
            // [M, k] nearest points of each centre.
            let d = centres.unsqueeze(1) - points.unsqueeze(0);
            let nn_idx = d
                .square()
                .sum_dim_intlist([2i64].as_slice(), false, Kind::Float)
                .topk(k, 1, false, true)
                .1;
            let flat = nn_idx.flatten(0, -1);
            let rel = (points
                .index_select(0, &flat)
                .view([*m.min(&centres.size()[0]), k, 3])
                - centres.unsqueeze(1))
                / 0.1;
            let input = match &feats {
                None => rel,
                Some(f) => {
                    let grouped = f.index_select(0, &flat).view([rel.size()[0], k, -1]);
                    Tensor::cat(&[rel, grouped], 2)
                }
            };
            let mlp = if level == 0 { &self.sa1 } else { &self.sa2 };
            let out = mlp.forward(&input).amax([1i64].as_slice(), false);
            levels.push((centres.shallow_clone(), out.shallow_clone()));
            points = centres;
            feats = Some(out);
        }
        CloudFeatures { levels }
    }

    /// Features `[Q, 96]` at query points `[Q, 3]` of one cloud.
    pub fn point_features(&self, cloud: &CloudFeatures, queries: &Tensor) -> Tensor {
        let parts: Vec<Tensor> = cloud
            .levels
            .iter()
            .map(|(centres, feats)| {
                let k = 3.min(centres.size()[0]);
                let d = (queries.unsqueeze(1) - centres.unsqueeze(0))
                    .square()
                    .sum_dim_intlist([2i64].as_slice(), false, Kind::Float);
                let (dist, idx) = d.topk(k, 1, false, true);
                let w = (dist + 1e-8).reciprocal();
                let w = &w / w.sum_dim_intlist([1i64].as_slice(), true, Kind::Float);
                let q = queries.size()[0];
                let gathered = feats.index_select(0, &idx.flatten(0, -1)).view([q, k, -1]);
                (gathered * w.unsqueeze(2)).sum_dim_intlist([1i64].as_slice(), false, Kind::Float)
            })
            .collect();
        self.project.forward(&Tensor::cat(&parts, 1))
    }
}
