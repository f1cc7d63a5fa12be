/*
 * libm_probe.c -- sin, cos, exp, log of the doubles in IN, written as raw doubles to OUT
 * (4 per argument). Compiled with gcc (glibc's libm) and with MinGW-w64 (its libmingwex, linked
 * into the program as into the FMU DLLs) by tests/test_interop_windows.py, which compares the
 * two: the only arithmetic the blocks' Linux and Windows binaries do not share.
 * Usage: libm_probe IN OUT
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char **argv)
{
    FILE *in, *out;
    double x, r[4];
    if (argc != 3) return 2;
    in = fopen(argv[1], "rb");
    out = fopen(argv[2], "wb");
    if (!in || !out) return 1;
    while (fread(&x, sizeof x, 1, in) == 1) {
        r[0] = sin(x);
        r[1] = cos(x);
        r[2] = exp(x);
        r[3] = log(fabs(x) + 1e-300);
        if (fwrite(r, sizeof r[0], 4, out) != 4) return 1;
    }
    fclose(in);
    return fclose(out) == 0 ? 0 : 1;
}
