"""ResNet-18 trunk, spatial softmax and random crop for image observations, written here so that
olaf needs no torchvision (PyPI's build does not import beside the CPU torch we pin)."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class BasicBlock(nn.Module):
    def __init__(self, in_ch: int, out_ch: int, stride: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(in_ch, out_ch, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(out_ch)
        self.conv2 = nn.Conv2d(out_ch, out_ch, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(out_ch)
        self.down = None
        if stride != 1 or in_ch != out_ch:
            self.down = nn.Sequential(nn.Conv2d(in_ch, out_ch, 1, stride, bias=False), nn.BatchNorm2d(out_ch))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        identity = x if self.down is None else self.down(x)
        out = F.relu(self.bn1(self.conv1(x)))
        return F.relu(self.bn2(self.conv2(out)) + identity)


class ResNet18Trunk(nn.Module):
    """The convolutional part of ResNet-18 (no pooling or classifier): stride 32, 512 channels.
    ``width`` scales the channel counts (64 is the standard network; tests use a narrow one)."""

    def __init__(self, width: int = 64) -> None:
        super().__init__()
        self.stem = nn.Sequential(
            nn.Conv2d(3, width, 7, 2, 3, bias=False), nn.BatchNorm2d(width), nn.ReLU(), nn.MaxPool2d(3, 2, 1)
        )
        layers, ch = [], width
        for i, out in enumerate((width, 2 * width, 4 * width, 8 * width)):
            stride = 1 if i == 0 else 2
            layers += [BasicBlock(ch, out, stride), BasicBlock(out, out, 1)]
            ch = out
        self.layers = nn.Sequential(*layers)
        self.out_channels = ch

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.layers(self.stem(x))


class SpatialSoftmax(nn.Module):
    """Expected image coordinates of ``num_kp`` learned keypoint maps: (B, 2 * num_kp)."""

    def __init__(self, in_channels: int, num_kp: int = 32) -> None:
        super().__init__()
        self.keypoints = nn.Conv2d(in_channels, num_kp, 1)
        self.log_temperature = nn.Parameter(torch.zeros(1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        maps = self.keypoints(x)
        b, k, h, w = maps.shape
        attention = torch.softmax(maps.reshape(b, k, h * w) / self.log_temperature.exp(), dim=-1)
        ys = torch.linspace(-1.0, 1.0, h, device=x.device)
        xs = torch.linspace(-1.0, 1.0, w, device=x.device)
        grid_y, grid_x = torch.meshgrid(ys, xs, indexing="ij")
        ex = (attention * grid_x.reshape(1, 1, -1)).sum(-1)
        ey = (attention * grid_y.reshape(1, 1, -1)).sum(-1)
        return torch.cat([ex, ey], dim=-1)


def crop_images(images: torch.Tensor, ratio: float, train: bool, generator: torch.Generator | None) -> torch.Tensor:
    """Random crops of ``ratio`` of the height and width when training, the centre crop otherwise."""
    if ratio >= 1.0:
        return images
    *_, h, w = images.shape
    ch, cw = max(1, int(round(h * ratio))), max(1, int(round(w * ratio)))
    if not train:
        top, left = (h - ch) // 2, (w - cw) // 2
        return images[..., top:top + ch, left:left + cw]
    n = images.shape[0]
    tops = torch.randint(0, h - ch + 1, (n,), generator=generator)
    lefts = torch.randint(0, w - cw + 1, (n,), generator=generator)
    return torch.stack([images[i, ..., t:t + ch, s:s + cw] for i, (t, s) in enumerate(zip(tops, lefts))])


class ImageEncoder(nn.Module):
    """uint8 HxWx3 image -> ``feature_dim`` features: crop, ResNet-18, spatial softmax, linear."""

    def __init__(self, feature_dim: int = 64, crop_ratio: float = 0.9, width: int = 64, num_kp: int = 32) -> None:
        super().__init__()
        self.crop_ratio = crop_ratio
        self.trunk = ResNet18Trunk(width)
        self.pool = SpatialSoftmax(self.trunk.out_channels, num_kp)
        self.proj = nn.Linear(2 * num_kp, feature_dim)

    def forward(self, images: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        lead = images.shape[:-3]
        x = images.reshape(-1, *images.shape[-3:]).permute(0, 3, 1, 2).float() / 255.0
        x = crop_images(x, self.crop_ratio, self.training, generator)
        return self.proj(self.pool(self.trunk(x))).reshape(*lead, -1)
