#!/usr/bin/python3
"""Writes the fuzzers' seed corpora (tests/fuzz/corpus/<name>/): small valid inputs of each
kind the readers accept, so that libFuzzer starts past the magic numbers. Run from anywhere;
needs python3-gdal (Debian's). The files are committed; rerun after changing this script."""
import os
import struct

from osgeo import gdal, osr

HERE = os.path.dirname(os.path.abspath(__file__))
X0, Y0 = 381000.0, 3951000.0


def out(name, fname, data):
    d = os.path.join(HERE, "corpus", name)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, fname), "wb") as f:
        f.write(data)


def tiff(bands, dtype=gdal.GDT_Float32, size=8, srs="EPSG:6677", gt=None, setup=None, co=()):
    path = "/vsimem/seed.tif"
    ds = gdal.GetDriverByName("GTiff").Create(path, size, size, bands, dtype, list(co))
    ds.SetGeoTransform(gt or (X0, 0.25, 0, Y0 + size * 0.25, 0, -0.25))
    s = osr.SpatialReference()
    s.SetFromUserInput(srs)
    ds.SetSpatialRef(s)
    for b in range(1, bands + 1):
        band = ds.GetRasterBand(b)
        band.Fill(10 * b)
        if setup:
            setup(ds, band, b)
    ds = None
    f = gdal.VSIFOpenL(path, "rb")
    gdal.VSIFSeekL(f, 0, 2)
    n = gdal.VSIFTellL(f)
    gdal.VSIFSeekL(f, 0, 0)
    data = gdal.VSIFReadL(1, n, f)
    gdal.VSIFCloseL(f)
    gdal.Unlink(path)
    return data


def geotiff():
    out("geotiff", "one_band.tif", tiff(1))
    out("geotiff", "three_bands_deflate.tif", tiff(3, co=["COMPRESS=DEFLATE", "TILED=YES",
                                                          "BLOCKXSIZE=16", "BLOCKYSIZE=16"],
                                                  size=32))

    def int_cm(ds, band, b):
        band.SetNoDataValue(-32768)
        band.SetUnitType("cm")
        band.SetScale(1.0)
        band.SetOffset(0.0)
        band.Fill(4000)

    out("geotiff", "int16_cm.tif", tiff(1, gdal.GDT_Int16, setup=int_cm))
    out("geotiff", "lonlat_warp.tif",
        tiff(1, srs="EPSG:4326", gt=(139.0, 1e-5, 0, 35.0, 0, -1e-5)))
    out("geotiff", "compound_vertical.tif", tiff(1, srs="EPSG:6677+6695"))


def orthophoto():
    def rgb(ds, band, b):
        band.SetColorInterpretation([gdal.GCI_RedBand, gdal.GCI_GreenBand, gdal.GCI_BlueBand,
                                     gdal.GCI_AlphaBand][b - 1])

    out("orthophoto", "rgb.tif", tiff(3, gdal.GDT_Byte, setup=rgb))
    out("orthophoto", "rgba.tif", tiff(4, gdal.GDT_Byte, setup=rgb, co=["ALPHA=YES"]))

    def palette(ds, band, b):
        t = gdal.ColorTable()
        t.SetColorEntry(0, (0, 0, 0, 0))
        t.SetColorEntry(1, (10, 200, 30, 255))
        band.SetRasterColorTable(t)
        band.SetNoDataValue(0)
        band.Fill(1)

    out("orthophoto", "palette.tif", tiff(1, gdal.GDT_Byte, setup=palette))
    out("orthophoto", "rgb_jpeg.tif", tiff(3, gdal.GDT_Byte, setup=rgb, size=16,
                                           co=["COMPRESS=JPEG", "TILED=YES", "BLOCKXSIZE=16",
                                               "BLOCKYSIZE=16"]))


def lzf_literal(data):
    """LZF made of literal runs only (valid for the decoder; no compression)."""
    outb = bytearray()
    for i in range(0, len(data), 32):
        chunk = data[i:i + 32]
        outb.append(len(chunk) - 1)
        outb += chunk
    return bytes(outb)


POINTS = [(X0 + 0.1 + i * 0.5, Y0 + 0.1 + j * 0.5, 1.0 + 0.1 * i) for i in range(6) for j in range(6)]


def pcd():
    head = ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity\n"
            "SIZE 8 8 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH %d\nHEIGHT 1\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS %d\nDATA %s\n")
    n = len(POINTS)
    ascii_body = "".join("%.3f %.3f %.3f 7\n" % p for p in POINTS)
    out("pcd", "ascii.pcd", (head % (n, n, "ascii") + ascii_body).encode())
    binary = b"".join(struct.pack("<dddI", *p, 7) for p in POINTS)
    out("pcd", "binary.pcd", (head % (n, n, "binary")).encode() + binary)
    soa = (b"".join(struct.pack("<d", p[0]) for p in POINTS) +
           b"".join(struct.pack("<d", p[1]) for p in POINTS) +
           b"".join(struct.pack("<f", p[2]) for p in POINTS) +
           b"".join(struct.pack("<I", 7) for p in POINTS))
    packed = lzf_literal(soa)
    out("pcd", "binary_compressed.pcd", (head % (n, n, "binary_compressed")).encode() +
        struct.pack("<II", len(packed), len(soa)) + packed)


def ply():
    n = len(POINTS)
    head = ("ply\nformat %s 1.0\ncomment crs EPSG:6677\nelement vertex %d\nproperty double x\n"
            "property double y\nproperty float z\nproperty uchar red\nelement face 1\n"
            "property list uchar int vertex_indices\nend_header\n")
    out("ply", "ascii.ply", (head % ("ascii", n) + "".join("%.3f %.3f %.3f 9\n" % p
                                                         for p in POINTS) + "3 0 1 2\n").encode())
    out("ply", "binary_le.ply", (head % ("binary_little_endian", n)).encode() +
        b"".join(struct.pack("<ddfB", *p, 9) for p in POINTS) + struct.pack("<Biii", 3, 0, 1, 2))
    out("ply", "binary_be.ply", (head % ("binary_big_endian", n)).encode() +
        b"".join(struct.pack(">ddfB", *p, 9) for p in POINTS) + struct.pack(">Biii", 3, 0, 1, 2))


def las(minor, fmt, rec_len, epsg=6677):
    header = 375 if minor == 4 else (235 if minor == 3 else 227)
    keys = struct.pack("<16H", 1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, epsg)
    vlr = struct.pack("<H16sHH32s", 0, b"LASF_Projection", 34735, len(keys), b"GeoKeys") + keys
    offset = header + len(vlr)
    h = bytearray(header)
    h[0:4] = b"LASF"
    h[24], h[25] = 1, minor
    struct.pack_into("<HII", h, 94, header, offset, 1)
    h[104] = fmt
    struct.pack_into("<HI", h, 105, rec_len, 0 if fmt >= 6 else len(POINTS))
    struct.pack_into("<6d", h, 131, 0.001, 0.001, 0.001, X0, Y0, 0.0)
    if minor == 4:
        struct.pack_into("<Q", h, 247, len(POINTS))
    pts = b""
    for p in POINTS:
        rec = bytearray(rec_len)
        struct.pack_into("<3i", rec, 0, round((p[0] - X0) * 1000), round((p[1] - Y0) * 1000),
                         round(p[2] * 1000))
        pts += rec
    return bytes(h) + vlr + pts


def las_all():
    out("las", "v12_format0.las", las(2, 0, 20))
    out("las", "v12_format1.las", las(2, 1, 28))
    out("las", "v14_format6.las", las(4, 6, 30))


def map_file():
    out("map_file", "two_nodes.txt",
        b"backhoe, 381000, 3951000: 0, 5\ndump_truck, 381003, 3951004: 5, 0\n")
    out("map_file", "three_nodes.txt",
        b"# comment\nsediment, 0, 0: 0, 10, 10\npole, 10, 0: 10, 0, 14.142\n"
        b"toilet, 0, 10: 10, 14.142, 0\n")
    cats = [b"backhoe", b"pole"]
    body = b"DGRM" + struct.pack("<BH", 1, len(cats))
    for c in cats:
        body += struct.pack("<B", len(c)) + c
    body += struct.pack("<I", 2) + struct.pack("<Hdd", 0, 1.0, 2.0) + struct.pack("<Hdd", 1, 3.5, -4.0)
    out("map_file", "binary.bin", body)


if __name__ == "__main__":
    gdal.UseExceptions()
    geotiff()
    orthophoto()
    pcd()
    ply()
    las_all()
    map_file()
