"""sensor_msgs/PointCloud2 <-> numpy, vectorised (no per-point Python loop).

Uses only the genpy message classes, not rospy.
"""
import numpy as np
from sensor_msgs.msg import PointCloud2, PointField



def _xyz_fields():
    # New objects per message: a message's fields are its own (a shared list would change every cloud at once).
    return [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, n in enumerate('xyz')]


_NUMPY_OF_DATATYPE = {
    PointField.INT8: 'i1', PointField.UINT8: 'u1', PointField.INT16: 'i2',
    PointField.UINT16: 'u2', PointField.INT32: 'i4', PointField.UINT32: 'u4',
    PointField.FLOAT32: 'f4', PointField.FLOAT64: 'f8',
}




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
        return PointCloud2(header=header, height=1, width=xyz.shape[0], fields=_xyz_fields(),
                           is_bigendian=False, point_step=12, row_step=12 * xyz.shape[0],
                           data=xyz.tobytes(), is_dense=True)
    rec = np.zeros(pts.shape[0], dtype=np.dtype({'names': ['x', 'y', 'z', 'scanner'],
                                                 'formats': ['<f4', '<f4', '<f4', 'u1'],
                                                 'offsets': [0, 4, 8, 12], 'itemsize': 16}))
    for i, axis in enumerate('xyz'[:pts.shape[1]]):
        rec[axis] = pts[:, i]
    rec['scanner'] = np.asarray(scanner)
    return PointCloud2(header=header, height=1, width=pts.shape[0], fields=_xyz_fields() + [PointField(name='scanner', offset=12, datatype=PointField.UINT8, count=1)],
                       is_bigendian=False, point_step=16, row_step=16 * pts.shape[0],
                       data=rec.tobytes(), is_dense=True)


def _field_format(cloud, field):
    """numpy format of one PointField, checked against the cloud's layout; ValueError says what is wrong."""
    if field.datatype not in _NUMPY_OF_DATATYPE:
        raise ValueError('PointCloud2 field %r has datatype %r, not one of PointField\'s 1-8'
                         % (field.name, field.datatype))
    fmt = ('>' if cloud.is_bigendian else '<') + _NUMPY_OF_DATATYPE[field.datatype]
    if field.offset < 0 or field.offset + np.dtype(fmt).itemsize > cloud.point_step:
        raise ValueError('PointCloud2 field %r at offset %d does not fit in point_step %d'
                         % (field.name, field.offset, cloud.point_step))
    return fmt


def _check_size(cloud):
    n = cloud.width * cloud.height
    if n and (cloud.row_step < cloud.point_step * cloud.width or len(cloud.data) < cloud.row_step * cloud.height):
        raise ValueError('PointCloud2 of %dx%d points (point_step %d, row_step %d) carries %d bytes of data'
                         % (cloud.width, cloud.height, cloud.point_step, cloud.row_step, len(cloud.data)))
    return n


def _records(cloud, dtype, n):
    if cloud.row_step == cloud.point_step * cloud.width:
        return np.frombuffer(cloud.data, dtype=dtype, count=n)
    rows = np.frombuffer(cloud.data, dtype=np.uint8, count=cloud.row_step * cloud.height).reshape(
        cloud.height, cloud.row_step)
    return np.frombuffer(rows[:, :cloud.point_step * cloud.width].tobytes(), dtype=dtype, count=n)


def cloud_scanners(cloud):
    """Set of the 'scanner' values in a PointCloud2, or None when it has no such field.

    ValueError when the field cannot be a scanner index (not an integer type,
    outside the point) or the cloud is shorter than its header says.
    """
    field = next((f for f in cloud.fields if f.name == 'scanner'), None)
    if field is None:
        return None
    fmt = _field_format(cloud, field)
    if np.dtype(fmt).kind not in 'iu':
        raise ValueError('PointCloud2 field \'scanner\' has datatype %d: a scanner index must be an integer '
                         'type (laser_node publishes uint8)' % field.datatype)
    n = _check_size(cloud)
    if n == 0:
        return set()
    dtype = np.dtype({'names': ['s'], 'formats': [fmt], 'offsets': [field.offset], 'itemsize': cloud.point_step})
    return set(np.unique(_records(cloud, dtype, n)['s']).tolist())


def cloud_to_points(cloud):
    """(N,3) float64 x, y, z of a PointCloud2; points with NaN/inf are dropped.

    ValueError, saying what is wrong, for a cloud that cannot be read: no x,
    y or z field, an unknown datatype, a field outside the point, too few bytes.
    """
    names = [f.name for f in cloud.fields]
    for axis in 'xyz':
        if axis not in names:
            raise ValueError('PointCloud2 has no %r field (fields: %s)' % (axis, names))
    by_name = {f.name: f for f in cloud.fields}
    dtype = np.dtype({
        'names': list('xyz'),
        'formats': [_field_format(cloud, by_name[a]) for a in 'xyz'],
        'offsets': [by_name[a].offset for a in 'xyz'],
        'itemsize': cloud.point_step,
    })
    n = _check_size(cloud)
    if n == 0:
        return np.zeros((0, 3))
    raw = _records(cloud, dtype, n)
    xyz = np.column_stack([raw[a].astype(float) for a in 'xyz'])
    return xyz[np.all(np.isfinite(xyz), axis=1)]
