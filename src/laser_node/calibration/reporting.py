"""The calibration report: what was saved (or why nothing was), its uncertainty and how it was got.

report() gives a dict of plain types for YAML (the node writes it beside
the transform file, README "Calibration report"); report_text() a few lines
for the operator. No ROS.
"""
import datetime
import math

from laser_node import geometry
from laser_node.calibration.stopping import target_sigma


def _utc(seconds):
    return datetime.datetime.fromtimestamp(float(seconds), datetime.timezone.utc).isoformat(timespec='seconds')


def report(history, params, started, finished, transform_file=None, reference_file=None, saved=None,
           refusal=None):
    """The calibration report (a dict for YAML): the saved (or last) result, its uncertainty and how it was got.

    `history`: the Calibrator's CycleResults; `saved`: the CycleResult that was
    written (None when none was); `started`, `finished`: [s] wall or ROS time;
    `refusal`: why the run ended without saving (stopping_decision), when it
    is more than the last cycle's reason.
    """
    last = history[-1] if history else None
    shown = saved or last
    out = {
        'result': 'saved' if saved is not None else 'refused',
        'reason': 'ok' if saved is not None else (refusal or (last.reason if last else 'no cycle ran')),
        'time': {'started_utc': _utc(started), 'finished_utc': _utc(finished),
                 'duration_s': round(float(finished - started), 3)},
        'files': {'transform': transform_file, 'reference': reference_file},
        'cycles': {'run': len(history), 'accepted': sum(c.accepted for c in history),
                   'reported_cycle': shown.cycle if shown else None,
                   'log': [c.describe() for c in history[-20:]]},
        'mode': {'precision': params.mode, 'poses': int(params.poses),
                 'left_to_base': [float(v) for v in params.left_to_base]},
    }
    if shown is None or shown.covariance is None:
        return out
    x, y, yaw = geometry.matrix_to_se2(shown.right_to_left)
    sx, sy, syaw = (float(v) for v in shown.sigma)
    weak_sigma, weak_deg = shown.weak_direction
    out.update({
        'transform': {'frame': 'laser_right -> laser_left', 'x_m': float(x), 'y_m': float(y),
                      'yaw_rad': float(yaw), 'yaw_deg': float(math.degrees(yaw) % 360.0),
                      'matrix': [[float(v) for v in row] for row in shown.right_to_left]},
        'uncertainty': {
            'sigma_x_m': sx, 'sigma_y_m': sy, 'sigma_yaw_rad': syaw, 'sigma_yaw_deg': math.degrees(syaw),
            'two_sigma': {'x_mm': 2e3 * sx, 'y_mm': 2e3 * sy, 'yaw_deg': 2.0 * math.degrees(syaw)},
            'covariance': {'order': 'x [m], y [m], yaw [rad] of laser_right in laser_left',
                           'matrix': [[float(v) for v in row] for row in shown.covariance]},
            'weakest_translation': {'sigma_m': float(weak_sigma),
                                    'direction_deg_in_base_footprint': float(weak_deg)},
            'limits': {'max_sigma_xy_m': float(params.max_sigma_xy), 'max_sigma_yaw_rad': float(params.max_sigma_yaw)},
            'targets': dict(zip(('sigma_xy_m', 'sigma_yaw_rad'), (float(v) for v in target_sigma(params)))),
            'inflation': {k: float(v) for k, v in (shown.inflation or {}).items()}},
        'residuals': {'point_to_line_rms_m': float(shown.residual_rms), 'pairs': int(shown.pairs),
                      'overlap_rms_m': float(shown.rms)},
        'overlap': {'points': int(shown.overlap_points), 'distance_m': float(params.overlap_distance)},
        'free_space_violations': {'share': float(shown.free_space_violations),
                                  'limit': float(params.max_free_space_violations)},
        'poses_used': {'count': int(shown.poses), 'scans_per_pose': [int(s) for s in shown.pose_scans]},
        'candidates_refined': int(shown.candidates),
    })
    return out


def report_text(data):
    """A few lines for the operator from a report dict."""
    lines = ['calibration %s%s' % (data['result'], '' if data['result'] == 'saved' else ': ' + data['reason'])]
    if 'transform' in data:
        t, u = data['transform'], data['uncertainty']
        lines.append('right -> left: x %.4f m, y %.4f m, yaw %.3f deg; 2-sigma: x %.2f mm, y %.2f mm, yaw %.4f deg'
                     % (t['x_m'], t['y_m'], t['yaw_deg'], u['two_sigma']['x_mm'], u['two_sigma']['y_mm'],
                        u['two_sigma']['yaw_deg']))
        lines.append('weakest translation: 1-sigma %.2f mm along %.0f deg in base_footprint; residual RMS %.2f mm '
                     'over %d pairs; %d overlapping points; %.1f %% free-space violations; %d pose(s) %s; '
                     '%d cycles in %.0f s'
                     % (u['weakest_translation']['sigma_m'] * 1e3,
                        u['weakest_translation']['direction_deg_in_base_footprint'],
                        data['residuals']['point_to_line_rms_m'] * 1e3, data['residuals']['pairs'],
                        data['overlap']['points'], 100.0 * data['free_space_violations']['share'],
                        data['poses_used']['count'], data['poses_used']['scans_per_pose'], data['cycles']['run'],
                        data['time']['duration_s']))
    return '\n'.join(lines)
