#!/usr/bin/env python3
"""camera_reference.py: an independent reference for tests/test_optics.c (lib/dfq_screen and
lib/dfq_optics, written from their header comments, not from the C code).

Writes camera_reference.inc beside this script:
- default layouts of a few picture sizes (ppm, left, top);
- screen pictures of chosen states in a small layout, pixel by pixel from the rule "pixel (c, r)
  shows the world point at its centre";
- optics outputs (floats before quantisation) of a fixed test image for several settings, with
  the sensor noise drawn from dfq_rng (xoshiro256** seeded by splitmix64, Marsaglia's polar
  method, as tests/reference/rng_reference.py).

Run: python3 tests/reference/camera_reference.py   (no third-party modules needed)
"""
import math
import os

WALLS = {(2, 0), (0, 1), (2, 1), (2, 2), (0, 5)}
GOAL = (4, 0)
M = (1 << 64) - 1


# ---- dfq_rng ------------------------------------------------------------------------------
class Rng:
    def __init__(self, seed):
        st = seed & M
        self.s = []
        for _ in range(4):
            st = (st + 0x9E3779B97F4A7C15) & M
            z = st
            z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M
            z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M
            self.s.append(z ^ (z >> 31))

    def next(self):
        s = self.s
        rotl = lambda x, k: ((x << k) | (x >> (64 - k))) & M
        result = (rotl((s[1] * 5) & M, 7) * 9) & M
        t = (s[1] << 17) & M
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = rotl(s[3], 45)
        return result

    def uniform(self):
        return (self.next() >> 11) * 2.0 ** -53

    def normal(self):
        while True:
            u = 2.0 * self.uniform() - 1.0
            v = 2.0 * self.uniform() - 1.0
            s = u * u + v * v
            if 0.0 < s < 1.0:
                return u * math.sqrt(-2.0 * math.log(s) / s)


# ---- the screen ---------------------------------------------------------------------------
def default_layout(w, h):
    ppm = max(1, int(0.9 * min(w, h)) // 6)
    return ppm, (w - 6 * ppm) // 2, (h - 6 * ppm) // 2


def screen(w, h, ppm, left, top, agent, background, state):
    out = []
    for r in range(h):
        for c in range(w):
            wx = (c + 0.5 - left) / ppm
            wy = 6 - (r + 0.5 - top) / ppm
            if not (0 <= wx < 6 and 0 <= wy < 6):
                out.append(background)
                continue
            v = 0
            cell = (int(wx), int(wy))
            if cell in WALLS:
                v = 128
            elif cell == GOAL:
                v = 64
            if state is not None:
                # the world pixel's centre, computed from world pixel indices as the header says
                px = ((c - left) + 0.5) / ppm
                py = ((6 * ppm - 1 - (r - top)) + 0.5) / ppm
                x, y = state
                if x - 0.5 * agent <= px < x + 0.5 * agent and y - 0.5 * agent <= py < y + 0.5 * agent:
                    v = 255
            out.append(v)
    return out


# ---- the optics ---------------------------------------------------------------------------
def optics(img, in_w, in_h, out_w, out_h, barrel, samples, vignetting, gradient, angle, sigma, rng):
    R = 0.5 * math.sqrt(out_w * out_w + out_h * out_h)
    a = math.radians(angle)
    out = []

    def px(x, y):
        x = min(max(x, 0), in_w - 1)
        y = min(max(y, 0), in_h - 1)
        return img[y * in_w + x]

    for j in range(out_h):
        for i in range(out_w):
            total = 0.0
            for q in range(samples):
                for p in range(samples):
                    xo = i + (p + 0.5) / samples
                    yo = j + (q + 0.5) / samples
                    u, v = (xo - out_w / 2) / R, (yo - out_h / 2) / R
                    f = (1 + barrel * (u * u + v * v)) / (1 + barrel)
                    xs = in_w / 2 + u * f * R * in_w / out_w - 0.5
                    ys = in_h / 2 + v * f * R * in_h / out_h - 0.5
                    x0, y0 = math.floor(xs), math.floor(ys)
                    fx, fy = xs - x0, ys - y0
                    top = (1 - fx) * px(x0, y0) + fx * px(x0 + 1, y0)
                    bottom = (1 - fx) * px(x0, y0 + 1) + fx * px(x0 + 1, y0 + 1)
                    total += (1 - fy) * top + fy * bottom
            xc, yc = i + 0.5, j + 0.5
            u, v = (xc - out_w / 2) / R, (yc - out_h / 2) / R
            gain = (1 - vignetting * (u * u + v * v)) * (
                1 + gradient * (math.cos(a) * (xc - out_w / 2) / (out_w / 2) + math.sin(a) * (out_h / 2 - yc) / (out_h / 2)))
            val = total / (samples * samples) / 255 * gain
            if sigma > 0:
                val += sigma * rng.normal()
            out.append(min(max(val, 0.0), 1.0))
    return out


def test_image(w, h):
    """A ramp with a bright square and a dark line: structure at every scale."""
    img = []
    for y in range(h):
        for x in range(w):
            v = (x * 37 + y * 91) % 256
            if 12 <= x < 20 and 8 <= y < 15:
                v = 255
            if x == 30:
                v = 0
            img.append(v)
    return img


def main():
    lines = ["/* camera_reference.inc: generated by camera_reference.py; do not edit. */"]
    sizes = [(320, 240), (80, 60), (640, 480), (100, 100), (6, 6), (7, 30)]
    lines.append("static const int ref_layouts[%d][5] = {  /* width, height, ppm, left, top */" % len(sizes))
    for w, h in sizes:
        lines.append("    {%d, %d, %d, %d, %d}," % ((w, h) + default_layout(w, h)))
    lines.append("};")

    # a small layout with the world partly off the picture on the right
    W, H, PPM, LEFT, TOP, AGENT, BG = 50, 40, 7, 3, 1, 0.6, 32
    states = [None, (0.5, 0.5), (3.5, 0.5), (5.95, 5.95), (0.05, 3.3), (1.95, 2.3), (4.5, 0.5), (2.97, 4.02)]
    lines.append("static const int ref_screen_geometry[5] = {%d, %d, %d, %d, %d};" % (W, H, PPM, LEFT, TOP))
    lines.append("static const double ref_screen_agent = %r;" % AGENT)
    lines.append("static const int ref_screen_background = %d;" % BG)
    lines.append("static const double ref_screen_states[%d][2] = {" % len(states))
    for s in states:
        lines.append("    {%s, %s}," % (("NAN", "NAN") if s is None else (repr(s[0]), repr(s[1]))))
    lines.append("};")
    lines.append("static const unsigned char ref_screens[%d][%d] = {" % (len(states), W * H))
    for s in states:
        img = screen(W, H, PPM, LEFT, TOP, AGENT, BG, s)
        lines.append("    {" + ",".join(str(v) for v in img) + "},")
    lines.append("};")

    IW, IH = 40, 30
    img = test_image(IW, IH)
    cases = [
        # out_w, out_h, barrel, samples, vignetting, gradient, angle, sigma, seed
        (16, 12, 0.0, 4, 0.0, 0.0, 0.0, 0.0, 0),
        (16, 12, 0.1, 1, 0.0, 0.0, 0.0, 0.0, 0),
        (16, 12, 0.0, 1, 0.3, 0.2, 30.0, 0.0, 0),
        (13, 11, 0.25, 3, 0.5, 0.4, -120.0, 0.0, 0),
        (16, 12, 0.08, 1, 0.3, 0.15, 30.0, 0.05, 7),
        (40, 30, 0.0, 1, 0.0, 0.0, 0.0, 0.0, 0),
    ]
    lines.append("static const int ref_optics_input_size[2] = {%d, %d};" % (IW, IH))
    lines.append("static const double ref_optics_cases[%d][9] = {" % len(cases))
    for c in cases:
        lines.append("    {" + ", ".join(repr(float(v)) for v in c) + "},")
    lines.append("};")
    lines.append("static const double ref_optics_out[%d][%d] = {" % (len(cases), IW * IH))
    for (ow, oh, k, smp, vig, grad, ang, sig, seed) in cases:
        out = optics(img, IW, IH, ow, oh, k, smp, vig, grad, ang, sig, Rng(seed))
        out += [0.0] * (IW * IH - len(out))
        lines.append("    {" + ",".join("%.9g" % v for v in out) + "},")
    lines.append("};")
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "camera_reference.inc")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    print("wrote", path)


if __name__ == "__main__":
    main()
