# The autoencoder's training step in eager PyTorch, layer for layer the one
# actaim's trainer runs in tch (trainer/src/autoencoder.rs with the default
# EncoderDescription: 4 convs k4 s2 p1 1->16->32->64->128 at 128x128, FC to
# 128, sigmoid; decoder FC + 4 transposed convs; MSE plus 1e-4 x the mean
# squared logit, LOGIT_PENALTY; Adam). Run by
# `actaim bench train` with the venv's python; prints one JSON line.
import json
import sys
import time

import torch
from torch import nn

batch, steps, warmup = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
torch.manual_seed(0)
ch = [1, 16, 32, 64, 128]


class AE(nn.Module):
    def __init__(self):
        super().__init__()
        self.convs = nn.ModuleList(nn.Conv2d(a, b, 4, 2, 1) for a, b in zip(ch, ch[1:]))
        self.linear = nn.Linear(128 * 8 * 8, 128)
        self.dlinear = nn.Linear(128, 128 * 8 * 8)
        rev = ch[::-1]
        self.deconvs = nn.ModuleList(nn.ConvTranspose2d(a, b, 4, 2, 1) for a, b in zip(rev, rev[1:]))

    def forward(self, x):
        for c in self.convs:
            x = torch.relu(c(x))
        logits = self.linear(x.flatten(1))
        x = torch.relu(self.dlinear(torch.sigmoid(logits))).view(-1, 128, 8, 8)
        for i, d in enumerate(self.deconvs):
            x = d(x)
            x = torch.relu(x) if i + 1 < len(self.deconvs) else torch.sigmoid(x)
        return x, logits


model = AE()
opt = torch.optim.Adam(model.parameters(), lr=1e-3)
x = torch.rand(batch, 1, 128, 128)
for i in range(warmup + steps):
    if i == warmup:
        start = time.perf_counter()
    opt.zero_grad()
    recon, logits = model(x)
    loss = torch.nn.functional.mse_loss(recon, x) + 1e-4 * logits.square().mean()
    loss.backward()
    opt.step()
elapsed = time.perf_counter() - start
print(json.dumps({"samples_per_s": batch * steps / elapsed, "threads": torch.get_num_threads()}))
