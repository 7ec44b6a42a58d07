#!/usr/bin/env python3
"""Independent reference for dfq_rprop: the four published RProp rules written out as the
papers' pseudocode (one if/elif/else per weight), in plain Python with float32 rounding.

  Rprop+  M. Riedmiller, H. Braun, "A direct adaptive method for faster backpropagation
          learning: the RPROP algorithm", ICNN 1993 (weight-backtracking).
  Rprop-, iRprop+, iRprop-  C. Igel, M. Huesken, "Improving the Rprop learning algorithm",
          NC 2000 (and "Empirical evaluation of the improved Rprop learning algorithms",
          Neurocomputing 50, 2003).

Unlike the C code (which compares signs, branch-free), this takes the sign of the product
g_{t-1} * g_t computed in double precision, where products of floats cannot underflow.
Every float32 operation of the C code is one correctly rounded double operation followed by
rounding to float32 (exact, since double has more than 2 * 24 + 2 bits).

Prints C initialisers: the inputs (initial weights, gradient and error sequences) and, for
every variant, the step size and the weight of every weight after every update. The output
is committed as rprop_reference.txt and pasted verbatim into tests/test_rprop.c.
"""
import struct

VARIANTS = ["RPROP_PLUS", "RPROP_MINUS", "IRPROP_PLUS", "IRPROP_MINUS"]


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def sign(x):
    return (x > 0) - (x < 0)


def run(variant, cfg, w0, grads, errors):
    """Returns [(deltas, weights)] after each update, all float32 values."""
    eta_plus, eta_minus, delta0, delta_min, delta_max = (f32(v) for v in cfg)
    n = len(w0)
    w = [f32(v) for v in w0]
    delta = [delta0] * n
    prev_grad = [0.0] * n
    prev_step = [0.0] * n
    prev_error = float("inf")
    out = []
    for grad, error in zip(grads, errors):
        grad = [f32(g) for g in grad]
        for i in range(n):
            g = grad[i]
            prod = prev_grad[i] * g  # double: no underflow for float32 inputs
            if variant == "RPROP_PLUS":
                if prod > 0:
                    delta[i] = min(f32(delta[i] * eta_plus), delta_max)
                    step = -sign(g) * delta[i]
                    w[i] = f32(w[i] + step)
                    prev_grad[i] = g
                elif prod < 0:
                    delta[i] = max(f32(delta[i] * eta_minus), delta_min)
                    step = -prev_step[i]  # backtrack: undo the previous step
                    w[i] = f32(w[i] + step)
                    prev_grad[i] = 0.0
                else:
                    step = -sign(g) * delta[i]
                    w[i] = f32(w[i] + step)
                    prev_grad[i] = g
                prev_step[i] = step
            elif variant == "RPROP_MINUS":
                if prod > 0:
                    delta[i] = min(f32(delta[i] * eta_plus), delta_max)
                elif prod < 0:
                    delta[i] = max(f32(delta[i] * eta_minus), delta_min)
                step = -sign(g) * delta[i]
                w[i] = f32(w[i] + step)
                prev_grad[i] = g
                prev_step[i] = step
            elif variant == "IRPROP_PLUS":
                if prod > 0:
                    delta[i] = min(f32(delta[i] * eta_plus), delta_max)
                    step = -sign(g) * delta[i]
                    w[i] = f32(w[i] + step)
                    prev_grad[i] = g
                elif prod < 0:
                    delta[i] = max(f32(delta[i] * eta_minus), delta_min)
                    if error > prev_error:
                        step = -prev_step[i]
                        w[i] = f32(w[i] + step)
                    else:
                        step = 0.0
                    prev_grad[i] = 0.0
                else:
                    step = -sign(g) * delta[i]
                    w[i] = f32(w[i] + step)
                    prev_grad[i] = g
                prev_step[i] = step
            elif variant == "IRPROP_MINUS":
                if prod > 0:
                    delta[i] = min(f32(delta[i] * eta_plus), delta_max)
                elif prod < 0:
                    delta[i] = max(f32(delta[i] * eta_minus), delta_min)
                    g = 0.0  # forget the gradient: no move now, no adaptation next time
                step = -sign(g) * delta[i]
                w[i] = f32(w[i] + step)
                prev_grad[i] = g
                prev_step[i] = step
            else:
                raise ValueError(variant)
        prev_error = error
        out.append((list(delta), list(w)))
    return out


def cf(x):
    """A C float literal that reads back as exactly the float32 value x."""
    s = "%.9g" % f32(x)
    if not any(c in s for c in ".en"):
        s += ".0"
    return s + "f"


def crow(values):
    return "{" + ", ".join(cf(v) for v in values) + "}"


def emit(name, cfg, w0, grads, errors):
    print("/* case %s: eta_plus %s, eta_minus %s, delta0 %s, delta_min %s, delta_max %s */"
          % ((name,) + tuple(cf(v) for v in cfg)))
    print("static const float %s_cfg[5] = %s;" % (name, crow(cfg)))
    print("static const float %s_w0[%d] = %s;" % (name, len(w0), crow(w0)))
    print("static const float %s_grad[%d][%d] = {" % (name, len(grads), len(w0)))
    for g in grads:
        print("    %s," % crow(g))
    print("};")
    print("static const double %s_error[%d] = {%s};"
          % (name, len(errors), ", ".join(repr(float(e)) for e in errors)))
    print("/* [variant: Rprop+, Rprop-, iRprop+, iRprop-][update][0: delta, 1: w][weight] */")
    print("static const float %s_want[4][%d][2][%d] = {" % (name, len(grads), len(w0)))
    for v in VARIANTS:
        print("    { /* %s */" % v)
        for t, (d, w) in enumerate(run(v, cfg, w0, grads, errors)):
            print("        {%s,\n         %s}, /* after update %d */" % (crow(d), crow(w), t + 1))
        print("    },")
    print("};")


# Default parameters. Five weights over ten updates:
#   0: the same sign throughout (step grows by 1.2 each time);
#   1: the sign flips every update;
#   2: zeros between sign changes and a run of equal signs;
#   3: a sign change followed by runs of the same sign;
#   4: tiny gradients whose float32 product underflows, still flipping sign.
# The errors go down, up, down, up, equal, ... so iRprop+ backtracks on some sign changes
# and not on others (E_t == E_{t-1} is not an increase).
emit("seq", (1.2, 0.5, 0.1, 1e-6, 50.0),
     [0.5, -0.25, 1.0, 2.0, 0.0],
     [[1.0, 1.0, 0.5, -2.0, 1e-30],
      [1.0, -1.0, 0.0, -2.0, -1e-30],
      [1.0, 1.0, -0.5, 3.0, 1e-30],
      [1.0, -1.0, 0.0, 3.0, 1e-30],
      [1.0, 1.0, 0.0, -1.0, -1e-30],
      [1.0, -1.0, 2.0, -1.0, -1e-30],
      [1.0, 1.0, 2.0, -1.0, 1e-30],
      [1.0, -1.0, -1.0, 4.0, 1e-30],
      [1.0, 1.0, -1.0, 4.0, -1e-30],
      [1.0, -1.0, 0.0, 4.0, 1e-30]],
     [10.0, 8.0, 9.0, 7.0, 7.5, 6.0, 6.0, 6.5, 5.0, 4.0])

# Clamping: eta_plus 2, eta_minus 0.25, delta0 1 within [0.1, 4]. Weight 0 grows
# 1 -> 2 -> 4 and stays at delta_max; weight 1 flips and shrinks to delta_min.
emit("clamp", (2.0, 0.25, 1.0, 0.1, 4.0),
     [0.0, 0.0],
     [[-1.0, 1.0],
      [-1.0, -1.0],
      [-1.0, 1.0],
      [-1.0, -1.0],
      [-1.0, 1.0],
      [-1.0, -1.0],
      [-1.0, 1.0]],
     [5.0, 6.0, 4.0, 5.0, 3.0, 4.0, 2.0])
