"""The Bayesian ERFNet in PyTorch with the reference's module tree (dmar-bonn/bayesian_erfnet
ERFNetModel: encoder.initial_block, encoder.layers.N, decoder.layers.N, decoder.output_conv),
so its state_dict keys are the tensor names of ipp-seg's safetensors checkpoints.
Shared by erfnet_roundtrip.py and bench_erfnet.py."""

import torch
import torch.nn as nn
import torch.nn.functional as F


def dropout_probs(variant: str, p: float):
    """[enc64, enc128 group 1, group 2, dec64, dec16 #1, dec16 #2] (the reference's placements)."""
    return {
        "standard": [p / 10, p, p, 0, 0, 0],
        "center": [0, 0, p, p, 0, 0],
        "classifier": [0, 0, 0, 0, 0, p],
        "all": [p] * 6,
    }[variant]


def channels(width: float):
    return [max(4, int(round(c * width))) for c in (16, 64, 128)]


class DownsamplerBlock(nn.Module):
    def __init__(self, cin, cout):
        super().__init__()
        self.conv = nn.Conv2d(cin, cout - cin, 3, stride=2, padding=1, bias=True)
        self.pool = nn.MaxPool2d(2, stride=2)
        self.bn = nn.BatchNorm2d(cout, eps=1e-3)

    def forward(self, x):
        return F.gelu(self.bn(torch.cat([self.conv(x), self.pool(x)], 1)))


class UpsamplerBlock(nn.Module):
    def __init__(self, cin, cout):
        super().__init__()
        self.conv = nn.ConvTranspose2d(cin, cout, 3, stride=2, padding=1, output_padding=1, bias=True)
        self.bn = nn.BatchNorm2d(cout, eps=1e-3)

    def forward(self, x):
        return F.gelu(self.bn(self.conv(x)))


class NonBottleneck1d(nn.Module):
    def __init__(self, c, p, d):
        super().__init__()
        self.conv3x1_1 = nn.Conv2d(c, c, (3, 1), padding=(1, 0), bias=True)
        self.conv1x3_1 = nn.Conv2d(c, c, (1, 3), padding=(0, 1), bias=True)
        self.bn1 = nn.BatchNorm2d(c, eps=1e-3)
        self.conv3x1_2 = nn.Conv2d(c, c, (3, 1), padding=(d, 0), dilation=(d, 1), bias=True)
        self.conv1x3_2 = nn.Conv2d(c, c, (1, 3), padding=(0, d), dilation=(1, d), bias=True)
        self.bn2 = nn.BatchNorm2d(c, eps=1e-3)
        self.dropout = nn.Dropout2d(p)

    def forward(self, x):
        y = F.gelu(self.conv3x1_1(x))
        y = F.gelu(self.bn1(self.conv1x3_1(y)))
        y = F.gelu(self.conv3x1_2(y))
        y = self.bn2(self.conv1x3_2(y))
        if self.dropout.p != 0:
            y = self.dropout(y)
        return F.gelu(y + x)


class Encoder(nn.Module):
    def __init__(self, c, p1, p2, p3):
        super().__init__()
        self.initial_block = DownsamplerBlock(3, c[0])
        self.layers = nn.ModuleList([DownsamplerBlock(c[0], c[1])])
        self.layers.extend(NonBottleneck1d(c[1], p1, 1) for _ in range(5))
        self.layers.append(DownsamplerBlock(c[1], c[2]))
        for p in (p2, p3):
            self.layers.extend(NonBottleneck1d(c[2], p, d) for d in (2, 4, 8, 16))

    def forward(self, x):
        x = self.initial_block(x)
        for layer in self.layers:
            x = layer(x)
        return x


class Decoder(nn.Module):
    def __init__(self, c, k, q1, q2, q3):
        super().__init__()
        self.layers = nn.ModuleList([
            UpsamplerBlock(c[2], c[1]), NonBottleneck1d(c[1], q1, 1), NonBottleneck1d(c[1], q1, 1),
            UpsamplerBlock(c[1], c[0]), NonBottleneck1d(c[0], q2, 1), NonBottleneck1d(c[0], q3, 1),
        ])
        self.output_conv = nn.ConvTranspose2d(c[0], k, 2, stride=2, padding=0, output_padding=0, bias=True)

    def forward(self, x):
        for layer in self.layers:
            x = layer(x)
        return self.output_conv(x)


class ERFNet(nn.Module):
    def __init__(self, num_classes=7, epistemic_version="all", dropout_prob=0.5, width_multiplier=1.0):
        super().__init__()
        c = channels(width_multiplier)
        p1, p2, p3, q1, q2, q3 = dropout_probs(epistemic_version, dropout_prob)
        self.encoder = Encoder(c, p1, p2, p3)
        self.decoder = Decoder(c, num_classes, q1, q2, q3)

    def forward(self, x):
        return self.decoder(self.encoder(x))
