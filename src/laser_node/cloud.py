"""sensor_msgs/PointCloud2 <-> numpy, vectorised (no per-point Python loop).

Uses only the genpy message classes, not rospy.
"""
import numpy as np
from sensor_msgs.msg import PointCloud2, PointField

_XYZ_FIELDS = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
               for i, n in enumerate('xyz')]
_NUMPY_OF_DATATYPE = {
    PointField.INT8: 'i1', PointField.UINT8: 'u1', PointField.INT16: 'i2',
    PointField.UINT16: 'u2', PointField.INT32: 'i4', PointField.UINT32: 'u4',
    PointField.FLOAT32: 'f4', PointField.FLOAT64: 'f8',
}


_SCANNER_FIELD = PointField(name='scanner', offset=12, datatype=PointField.UINT8, count=1)


def points_to_cloud(points, header, scanner=None):
    """PointCloud2 (x, y, z float32, unorganised) of (N,2) or (N,3) points [m].

    `scanner`, optional, (N,) small integers: which scanner saw each point
    (laser_node: 0 laser_left, 1 laser_right), as a uint8 field 'scanner'.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError('expected (N,2) or (N,3) points, got shape %s' % (pts.shape,))
    if scanner is None:
        xyz = np.zeros((pts.shape[0], 3), dtype='<f4')
        xyz[:, :pts.shape[1]] = pts
        return PointCloud2(header=header, height=1, width=xyz.shape[0], fields=_XYZ_FIELDS,
                           is_bigendian=False, point_step=12, row_step=12 * xyz.shape[0],
                           data=xyz.tobytes(), is_dense=True)
    rec = np.zeros(pts.shape[0], dtype=np.dtype({'names': ['x', 'y', 'z', 'scanner'],
                                                 'formats': ['<f4', '<f4', '<f4', 'u1'],
                                                 'offsets': [0, 4, 8, 12], 'itemsize': 16}))
    for i, axis in enumerate('xyz'[:pts.shape[1]]):
        rec[axis] = pts[:, i]
    rec['scanner'] = np.asarray(scanner)
    return PointCloud2(header=header, height=1, width=pts.shape[0], fields=_XYZ_FIELDS + [_SCANNER_FIELD],
                       is_bigendian=False, point_step=16, row_step=16 * pts.shape[0],
                       data=rec.tobytes(), is_dense=True)


def cloud_scanners(cloud):
    """Set of the 'scanner' values in a PointCloud2, or None when it has no such field."""
    field = next((f for f in cloud.fields if f.name == 'scanner'), None)
    if field is None or cloud.width * cloud.height == 0:
        return None if field is None else set()
    dtype = np.dtype({'names': ['s'], 'formats': [_NUMPY_OF_DATATYPE[field.datatype]],
                      'offsets': [field.offset], 'itemsize': cloud.point_step})
    return set(np.unique(np.frombuffer(cloud.data, dtype=dtype, count=cloud.width * cloud.height)['s']).tolist())


def cloud_to_points(cloud):
    """(N,3) float64 x, y, z of a PointCloud2; points with NaN/inf are dropped."""
    names = [f.name for f in cloud.fields]
    for axis in 'xyz':
        if axis not in names:
            raise ValueError('PointCloud2 has no %r field (fields: %s)' % (axis, names))
    endian = '>' if cloud.is_bigendian else '<'
    dtype = np.dtype({
        'names': list('xyz'),
        'formats': [endian + _NUMPY_OF_DATATYPE[f.datatype] for a in 'xyz'
                    for f in cloud.fields if f.name == a],
        'offsets': [f.offset for a in 'xyz' for f in cloud.fields if f.name == a],
        'itemsize': cloud.point_step,
    })
    n = cloud.width * cloud.height
    if n == 0:
        return np.zeros((0, 3))
    if cloud.row_step == cloud.point_step * cloud.width:
        raw = np.frombuffer(cloud.data, dtype=dtype, count=n)
    else:
        rows = np.frombuffer(cloud.data, dtype=np.uint8).reshape(cloud.height, cloud.row_step)
        raw = np.frombuffer(rows[:, :cloud.point_step * cloud.width].tobytes(), dtype=dtype, count=n)
    xyz = np.column_stack([raw[a].astype(float) for a in 'xyz'])
    return xyz[np.all(np.isfinite(xyz), axis=1)]
