/* The XDMF sidecar of a finished result file (gr_result_xdmf_write): an XML
 * description of its particle frames and (r, z) field snapshots, so ParaView
 * (and other XDMF readers) open them directly. The sidecar holds no data: it
 * points into the result file by its name relative to the sidecar. */
#include "result_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "h5util.h"

/* One row k of a [*][inner...] dataset: an XDMF hyperslab out of the whole
 * dataset, declared of `shape` (NULL: the inner dimensions). */
static void slab(FILE *o, const char *h5, const char *path, hsize_t k, hsize_t rows,
                 const hsize_t *inner, int ninner, const char *shape, const char *type,
                 int precision)
{
    char dims[64] = "", whole[64] = "", start[64] = "0", stride[64] = "1", count[64] = "1";
    for (int i = 0; i < ninner; i++) {
        size_t n = strlen(dims);
        snprintf(dims + n, sizeof dims - n, "%s%llu", i ? " " : "", (unsigned long long)inner[i]);
        n = strlen(start);
        snprintf(start + n, sizeof start - n, " 0");
        n = strlen(stride);
        snprintf(stride + n, sizeof stride - n, " 1");
        n = strlen(count);
        snprintf(count + n, sizeof count - n, " %llu", (unsigned long long)inner[i]);
    }
    snprintf(whole, sizeof whole, "%llu %s", (unsigned long long)rows, dims);
    fprintf(o,
            "        <DataItem ItemType=\"HyperSlab\" Dimensions=\"%s\" Type=\"HyperSlab\">\n"
            "          <DataItem Dimensions=\"3 %d\" Format=\"XML\">%llu%s %s %s</DataItem>\n"
            "          <DataItem Dimensions=\"%s\" NumberType=\"%s\" Precision=\"%d\" "
            "Format=\"HDF\">%s:%s</DataItem>\n"
            "        </DataItem>\n",
            shape ? shape : dims, ninner + 1, (unsigned long long)k, start + 1, stride, count,
            whole, type, precision, h5, path);
}

static void attribute(FILE *o, const char *name, const char *kind, const char *center,
                      const char *h5, const char *path, hsize_t k, hsize_t rows,
                      const hsize_t *inner, int ninner, const char *shape, const char *type,
                      int precision)
{
    fprintf(o, "      <Attribute Name=\"%s\" AttributeType=\"%s\" Center=\"%s\">\n", name, kind,
            center);
    slab(o, h5, path, k, rows, inner, ninner, shape, type, precision);
    fprintf(o, "      </Attribute>\n");
}

static void particles(FILE *o, hid_t f, const char *h5)
{
    double *t = NULL;
    hsize_t nt = 0, rows = 0, n = 0;
    if (h5u_read_all(f, "/particles/grains/position/time", H5T_NATIVE_DOUBLE, (void **)&t, &nt,
                     NULL) != GR_OK ||
        h5u_rows(f, "/particles/grains/position/value", &rows, &n, NULL) != GR_OK) {
        free(t);
        return;
    }
    n /= 3;
    if (rows < nt)
        nt = rows;
    fprintf(o, "    <Grid Name=\"particles\" GridType=\"Collection\" "
               "CollectionType=\"Temporal\">\n");
    hsize_t v3[2] = {n, 3}, v1[1] = {n};
    for (hsize_t k = 0; k < nt; k++) {
        fprintf(o,
                "    <Grid Name=\"frame %llu\" GridType=\"Uniform\">\n"
                "      <Time Value=\"%.17g\"/>\n"
                "      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"%llu\" "
                "NodesPerElement=\"1\"/>\n"
                "      <Geometry GeometryType=\"XYZ\">\n",
                (unsigned long long)k, t[k], (unsigned long long)n);
        slab(o, h5, "/particles/grains/position/value", k, rows, v3, 2, NULL, "Float", 8);
        fprintf(o, "      </Geometry>\n");
        attribute(o, "velocity", "Vector", "Node", h5, "/particles/grains/velocity/value", k, rows,
                  v3, 2, NULL, "Float", 8);
        if (h5u_exists(f, "/particles/grains/angular_velocity/value"))
            attribute(o, "angular_velocity", "Vector", "Node", h5,
                      "/particles/grains/angular_velocity/value", k, rows, v3, 2, NULL, "Float", 8);
        attribute(o, "id", "Scalar", "Node", h5, "/particles/grains/id/value", k, rows, v1, 1, NULL,
                  "Int", 8);
        attribute(o, "radius", "Scalar", "Node", h5, "/particles/grains/radius/value", k, rows, v1,
                  1, NULL, "Float", 8);
        fprintf(o, "    </Grid>\n");
    }
    fprintf(o, "    </Grid>\n");
    free(t);
}

static int attr_int(hid_t f, const char *name, int *v)
{
    int64_t x = 0;
    hid_t g = H5Gopen2(f, "/fields", H5P_DEFAULT);
    GrStatus st = g < 0 ? GR_ERR_IO : h5u_read_attr_i64(g, name, &x, NULL);
    if (g >= 0)
        H5Gclose(g);
    *v = (int)x;
    return st == GR_OK;
}

static int attr_dbl(hid_t f, const char *name, double *v)
{
    hid_t g = H5Gopen2(f, "/fields", H5P_DEFAULT);
    GrStatus st = g < 0 ? GR_ERR_IO : h5u_read_attr_double(g, name, v, NULL);
    if (g >= 0)
        H5Gclose(g);
    return st == GR_OK;
}

static void fields(FILE *o, hid_t f, const char *h5)
{
    static const char *names[] = {"count", "vz", "vr", "density", "pressure"};
    int nr = 0, nz = 0;
    double b = 0, z0 = 0, r0 = 0, cx = 0, cy = 0;
    double *t = NULL;
    hid_t pk = H5Gopen2(f, "/packing", H5P_DEFAULT);
    if (pk >= 0) {
        if (h5u_read_attr_double(pk, "center_x", &cx, NULL) != GR_OK || !isfinite(cx))
            cx = 0;
        if (h5u_read_attr_double(pk, "center_y", &cy, NULL) != GR_OK || !isfinite(cy))
            cy = 0;
        H5Gclose(pk);
    }
    hsize_t nt = 0, rows = 0;
    if (!attr_int(f, "nr", &nr) || !attr_int(f, "nz", &nz) || !attr_dbl(f, "bin_size", &b) ||
        !attr_dbl(f, "z0", &z0) || !attr_dbl(f, "r0", &r0) || nr < 1 || nz < 1 ||
        h5u_read_all(f, "/fields/time", H5T_NATIVE_DOUBLE, (void **)&t, &nt, NULL) != GR_OK ||
        h5u_rows(f, "/fields/count", &rows, NULL, NULL) != GR_OK) {
        free(t);
        return;
    }
    if (rows < nt)
        nt = rows;
    hsize_t cells[2] = {(hsize_t)nz, (hsize_t)nr};
    char shape[48]; /* a scalar per cell of the grid, declared 3-D (2-D reads as vectors) */
    snprintf(shape, sizeof shape, "%d 1 %d", nz, nr);
    fprintf(o, "    <Grid Name=\"fields\" GridType=\"Collection\" CollectionType=\"Temporal\">\n");
    for (hsize_t k = 0; k < nt; k++) {
        /* the (r, z) plane as the vertical half-plane x = centre_x + r about
         * y = centre_y of the particles' frame, one bin thick (cells of a
         * zero-thickness grid would get no storage in ParaView's reader);
         * XDMF lists z first */
        fprintf(o,
                "    <Grid Name=\"snapshot %llu\" GridType=\"Uniform\">\n"
                "      <Time Value=\"%.17g\"/>\n"
                "      <Topology TopologyType=\"3DCoRectMesh\" Dimensions=\"%d 2 %d\"/>\n"
                "      <Geometry GeometryType=\"ORIGIN_DXDYDZ\">\n"
                "        <DataItem Dimensions=\"3\" NumberType=\"Float\" Precision=\"8\" "
                "Format=\"XML\">%.17g %.17g %.17g</DataItem>\n"
                "        <DataItem Dimensions=\"3\" NumberType=\"Float\" Precision=\"8\" "
                "Format=\"XML\">%.17g %.17g %.17g</DataItem>\n"
                "      </Geometry>\n",
                (unsigned long long)k, t[k], nz + 1, nr + 1, z0, cy - 0.5 * b, cx + r0, b, b, b);
        for (int i = 0; i < 5; i++) {
            char path[32];
            snprintf(path, sizeof path, "/fields/%s", names[i]);
            if (h5u_exists(f, path))
                attribute(o, names[i], "Scalar", "Cell", h5, path, k, rows, cells, 2, shape,
                          "Float", 4);
        }
        fprintf(o, "    </Grid>\n");
    }
    fprintf(o, "    </Grid>\n");
    free(t);
}

void gr_result_xdmf_path(const char *h5path, char *out, size_t len)
{
    size_t n = strlen(h5path);
    if (n > 3 && strcmp(h5path + n - 3, ".h5") == 0)
        n -= 3;
    snprintf(out, len, "%.*s.xdmf", (int)n, h5path);
}

GrStatus gr_result_xdmf_write(const char *h5path, GrError *err)
{
    char xdmf[4112], tmp[4128];
    gr_result_xdmf_path(h5path, xdmf, sizeof xdmf);
    snprintf(tmp, sizeof tmp, "%s.tmp", xdmf);
    const char *base = strrchr(h5path, '/');
    base = base ? base + 1 : h5path;
    if (strpbrk(base, "<>&\"'"))
        return gr_error_set(err, GR_ERR_INVALID, NULL,
                            "no XDMF sidecar: the result's name '%s' needs XML escapes", base);
    hid_t f = H5Fopen(h5path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0)
        return gr_error_set(err, GR_ERR_IO, NULL, "cannot open '%s' for its XDMF sidecar", h5path);
    FILE *o = fopen(tmp, "w");
    if (!o) {
        H5Fclose(f);
        return gr_error_set(err, GR_ERR_IO, NULL, "cannot create '%s'", tmp);
    }
    fprintf(o, "<?xml version=\"1.0\" ?>\n"
               "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
               "<Xdmf Version=\"2.0\">\n"
               "  <Domain>\n");
    if (h5u_exists(f, "/particles/grains/position/value"))
        particles(o, f, base);
    if (h5u_exists(f, "/fields/count"))
        fields(o, f, base);
    fprintf(o, "  </Domain>\n</Xdmf>\n");
    H5Fclose(f);
    int bad = ferror(o);
    bad |= fclose(o) != 0;
    if (bad || rename(tmp, xdmf) != 0) {
        remove(tmp);
        return gr_error_set(err, GR_ERR_IO, NULL, "cannot write '%s'", xdmf);
    }
    return GR_OK;
}
