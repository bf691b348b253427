#!/usr/bin/env python3
"""Seeds for the file-reader fuzz targets, from the project's own files and the shared data:

  make_seeds.py SEEDS_DIR SHARED_DATA_DIR

fuzz_cloud_file: the first points of the real scans, rewritten as every format the reader takes
(PCD ascii, binary, binary_compressed; PLY ascii, binary little and big endian; KITTI .bin), each
prefixed with the target's format byte. fuzz_text: the first lines of the real IMU files and
trajectories (format byte first). fuzz_pipeline, fuzz_scenario: config/ as it is. Files missing
from the shared data are skipped; tests/data gives enough for every target alone."""
import glob
import os
import shutil
import struct
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def pcd_points(path, count):
    """The first `count` points of a binary PCD: (fields, sizes, types, records)."""
    data = open(path, 'rb').read()
    header, pos = {}, 0
    while True:
        end = data.index(b'\n', pos)
        line = data[pos:end].decode()
        pos = end + 1
        if line.startswith('#'):
            continue
        key, *values = line.split()
        header[key] = values
        if key == 'DATA':
            break
    sizes = [int(s) for s in header['SIZE']]
    record = sum(sizes)
    rows = [data[pos + i * record:pos + (i + 1) * record] for i in range(count)]
    return header['FIELDS'], sizes, header['TYPE'], rows


def unpack_row(row, sizes, types):
    codes = {('F', 4): 'f', ('F', 8): 'd', ('U', 1): 'B', ('U', 2): 'H', ('U', 4): 'I', ('I', 4): 'i'}
    fmt = '<' + ''.join(codes[(t, s)] for s, t in zip(sizes, types))
    return struct.unpack(fmt, row)


def lzf_literals(data):
    """Valid LZF made of literal runs only (what a decoder must take as well as back references)."""
    out = bytearray()
    for i in range(0, len(data), 32):
        chunk = data[i:i + 32]
        out.append(len(chunk) - 1)
        out += chunk
    return bytes(out)


def lzf_with_references(data):
    """LZF with a back reference wherever the last 3+ bytes repeat 4 bytes back (float runs)."""
    out, literal, i = bytearray(), bytearray(), 0
    def flush():
        for k in range(0, len(literal), 32):
            chunk = literal[k:k + 32]
            out.append(len(chunk) - 1)
            out.extend(chunk)
        literal.clear()
    while i < len(data):
        n = 0
        while i >= 4 and i + n < len(data) and n < 264 and data[i + n] == data[i + n - 4]:
            n += 1
        if n >= 3:
            flush()
            length, back = n - 2, 3
            if length < 7:
                out.append((length << 5) | (back >> 8))
            else:
                out.append((7 << 5) | (back >> 8))
                out.append(length - 7)
            out.append(back & 0xff)
            i += n
        else:
            literal.append(data[i])
            i += 1
    flush()
    return bytes(out)


def pcd(fields, sizes, types, rows, encoding):
    head = ('# .PCD v0.7 - fuzz seed\nVERSION 0.7\nFIELDS %s\nSIZE %s\nTYPE %s\nCOUNT %s\nWIDTH %d\nHEIGHT 1\n'
            'VIEWPOINT 0 0 0 1 0 0 0\nPOINTS %d\nDATA %s\n' % (' '.join(fields), ' '.join(map(str, sizes)), ' '.join(types),
                                                             ' '.join('1' * len(fields)), len(rows), len(rows), encoding))
    if encoding == 'ascii':
        body = ''.join(' '.join(repr(v) for v in unpack_row(r, sizes, types)) + '\n' for r in rows).encode()
        return head.encode() + body
    if encoding == 'binary':
        return head.encode() + b''.join(rows)
    columns = b''
    offset = 0
    for s in sizes:
        columns += b''.join(r[offset:offset + s] for r in rows)
        offset += s
    packed = lzf_with_references(columns)
    return head.encode() + struct.pack('<II', len(packed), len(columns)) + packed


def ply(fields, sizes, types, rows, fmt):
    names = {('F', 4): 'float', ('F', 8): 'double', ('U', 1): 'uchar', ('U', 2): 'ushort', ('U', 4): 'uint', ('I', 4): 'int'}
    head = 'ply\nformat %s 1.0\ncomment fuzz seed\nelement vertex %d\n' % (fmt, len(rows))
    head += ''.join('property %s %s\n' % (names[(t, s)], f) for f, s, t in zip(fields, sizes, types))
    head += 'element face 0\nproperty list uchar int vertex_indices\nend_header\n'
    values = [unpack_row(r, sizes, types) for r in rows]
    if fmt == 'ascii':
        return (head + ''.join(' '.join(repr(v) for v in row) + '\n' for row in values)).encode()
    codes = {('F', 4): 'f', ('F', 8): 'd', ('U', 1): 'B', ('U', 2): 'H', ('U', 4): 'I', ('I', 4): 'i'}
    order = '<' if fmt == 'binary_little_endian' else '>'
    row_fmt = order + ''.join(codes[(t, s)] for s, t in zip(sizes, types))
    return head.encode() + b''.join(struct.pack(row_fmt, *row) for row in values)


def write(folder, name, data):
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, name), 'wb') as f:
        f.write(data)


def head_lines(path, count):
    with open(path, 'rb') as f:
        return b''.join(f.readline() for _ in range(count))


def main():
    seeds, shared = sys.argv[1], sys.argv[2]
    clouds = os.path.join(seeds, 'fuzz_cloud_file')
    scan = os.path.join(ROOT, 'tests/data/ouster_os1_128_small/frame_0.pcd')
    fields, sizes, types, rows = pcd_points(scan, 12)
    for encoding in ('ascii', 'binary', 'binary_compressed'):
        write(clouds, 'ouster_%s.pcd' % encoding, b'\0' + pcd(fields, sizes, types, rows, encoding))
    for fmt in ('ascii', 'binary_little_endian', 'binary_big_endian'):
        write(clouds, 'ouster_%s.ply' % fmt, b'\1' + ply(fields, sizes, types, rows, fmt))
    # small_gicp's PLY header (x y z scalar_intensity), with its first 8 vertices.
    gicp = open(os.path.join(ROOT, 'tests/data/small_gicp_pair/source.ply'), 'rb').read()
    end = gicp.index(b'end_header\n') + len(b'end_header\n')
    head = gicp[:end].decode('latin-1')
    count = head.split('element vertex ')[1].split('\n')[0]
    head = head.replace('element vertex ' + count, 'element vertex 8')
    write(clouds, 'small_gicp.ply', b'\1' + head.encode('latin-1') + gicp[end:end + 8 * 16])
    kitti = os.path.join(shared, 'registration/kitti00/000000.bin')
    if os.path.exists(kitti):
        write(clouds, 'kitti.bin', b'\2' + open(kitti, 'rb').read()[:16 * 16])
    else:
        write(clouds, 'kitti.bin', b'\2' + b''.join(struct.pack('<ffff', *r[:4]) for r in (unpack_row(x, sizes, types) for x in rows)))

    text = os.path.join(seeds, 'fuzz_text')
    write(text, 'imu_ouster.csv', b'\1' + head_lines(os.path.join(ROOT, 'tests/data/ouster_os1_128_small/imu.csv'), 8))
    real_imu = os.path.join(shared, 'imu/real_imu_with_trajectory/imu.txt')
    if os.path.exists(real_imu):
        write(text, 'imu_real.txt', b'\0' + head_lines(real_imu, 8))
    write(text, 'imu_header.csv', b'\0# comment\nstamp,ax,ay,az,gx,gy,gz\n0.0,0,0,9.8,0,0,0\n0.01,0.1,0,9.8,0,0,0.01\n')
    traj = os.path.join(shared, 'imu/real_imu_with_trajectory/traj.txt')
    if os.path.exists(traj):
        write(text, 'traj.tum', b'\2' + head_lines(traj, 6))
    write(text, 'small.tum', b'\2# stamp x y z qx qy qz qw\n0 0 0 0 0 0 0 1\n0.1 0.1 0 0 0 0 0.0499792 0.9987503\n')
    gt = os.path.join(shared, 'trajectories/evo_kitti00/KITTI_00_gt.txt')
    if os.path.exists(gt):
        write(text, 'kitti00.txt', b'\3' + head_lines(gt, 4))
    write(text, 'small.kitti', b'\3' + b'1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0.5 0 1 0 0 0 0 1 0\n')

    for name, pattern in (('fuzz_pipeline', 'config/*.yaml'), ('fuzz_pipeline', 'tests/data/config/*.yaml'),
                          ('fuzz_scenario', 'config/scenarios/*.yaml')):
        os.makedirs(os.path.join(seeds, name), exist_ok=True)
        for path in glob.glob(os.path.join(ROOT, pattern)):
            shutil.copy(path, os.path.join(seeds, name, os.path.basename(os.path.dirname(path)) + '_' + os.path.basename(path)))


if __name__ == '__main__':
    main()
