/* The first-order-hold recursion of the half-car in physical coordinates, the plain way: the
 * compiled-loop anchor of bench_simulation.py (built there with gcc -O3, sizes as -D macros).
 *
 *   x[k] = Phi x[k-1] + G0 u[k-1] + G1 (u[k] - u[k-1]),
 *   y[k] = C x[k] + D u[k] + E (u[k] - u[k-1]) fs,
 *
 * row-major matrices; x (NX) and u_prev (NU) are updated in place; fresh != 0: sample 0 is x
 * itself (no step, zero road slope). */
#ifndef NX
#define NX 10
#endif
#ifndef NU
#define NU 2
#endif
#ifndef NY
#define NY 9
#endif

void foh_physical(long n, int fresh, const double *Phi, const double *G0, const double *G1,
                  const double *C, const double *D, const double *E, double fs, const double *u,
                  double *x, double *u_prev, double *y)
{
    double xn[NX], du[NU];
    for (long k = 0; k < n; k++) {
        const double *uk = u + k * NU;
        for (int j = 0; j < NU; j++)
            du[j] = uk[j] - u_prev[j];
        if (k > 0 || !fresh) {
            for (int i = 0; i < NX; i++) {
                double s = 0.0;
                for (int j = 0; j < NX; j++)
                    s += Phi[i * NX + j] * x[j];
                for (int j = 0; j < NU; j++)
                    s += G0[i * NU + j] * u_prev[j] + G1[i * NU + j] * du[j];
                xn[i] = s;
            }
            for (int i = 0; i < NX; i++)
                x[i] = xn[i];
        }
        for (int o = 0; o < NY; o++) {
            double s = 0.0;
            for (int i = 0; i < NX; i++)
                s += C[o * NX + i] * x[i];
            for (int j = 0; j < NU; j++)
                s += D[o * NU + j] * uk[j] + E[o * NU + j] * du[j] * fs;
            y[k * NY + o] = s;
        }
        for (int j = 0; j < NU; j++)
            u_prev[j] = uk[j];
    }
}
