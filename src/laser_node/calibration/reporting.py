"""The calibration report: what was saved (or why nothing was), its uncertainty and how it was got.

report() gives a dict of plain types for YAML (the node writes it beside
the transform file, README "Calibration report"), joint_report() the same
kind for the joint calibration of N scanners (beside mountings.yaml, one
entry per scanner); write_report() writes either atomically, report_text()
gives a few lines for the operator. No ROS.
"""
import datetime
import math

import numpy as np
import yaml

from laser_node import files, geometry
from laser_node.calibration.fit import weakest_translation
from laser_node.calibration.stopping import target_sigma


def _utc(seconds):
    return datetime.datetime.fromtimestamp(float(seconds), datetime.timezone.utc).isoformat(timespec='seconds')


def _run(history, started, finished, saved, refusal, files, mode):
    """The report's part common to both calibrations: outcome, time, files, cycles and mode."""
    last = history[-1] if history else None
    shown = saved or last
    return {
        'result': 'saved' if saved is not None else 'refused',
        'reason': 'ok' if saved is not None else (refusal or (last.reason if last else 'no cycle ran')),
        'time': {'started_utc': _utc(started), 'finished_utc': _utc(finished),
                 'duration_s': round(float(finished - started), 3)},
        'files': files,
        'cycles': {'run': len(history), 'accepted': sum(c.accepted for c in history),
                   'reported_cycle': shown.cycle if shown else None,
                   'log': [c.describe() for c in history[-20:]]},
        'mode': mode,
    }


def _uncertainty(sigma, covariance, weakest, order, params, inflation):
    """The uncertainty of one mounting: 1- and 2-sigma, the covariance (`order` names its rows), the weakest
    translation ((1-sigma m, direction deg in base_footprint)), the limits and targets of `params`."""
    sx, sy, syaw = (float(v) for v in sigma)
    return {
        'sigma_x_m': sx, 'sigma_y_m': sy, 'sigma_yaw_rad': syaw, 'sigma_yaw_deg': math.degrees(syaw),
        'two_sigma': {'x_mm': 2e3 * sx, 'y_mm': 2e3 * sy, 'yaw_deg': 2.0 * math.degrees(syaw)},
        'covariance': {'order': order, 'matrix': [[float(v) for v in row] for row in covariance]},
        'weakest_translation': {'sigma_m': float(weakest[0]), 'direction_deg_in_base_footprint': float(weakest[1])},
        'limits': {'max_sigma_xy_m': float(params.max_sigma_xy), 'max_sigma_yaw_rad': float(params.max_sigma_yaw)},
        'targets': dict(zip(('sigma_xy_m', 'sigma_yaw_rad'), (float(v) for v in target_sigma(params)))),
        'inflation': {k: float(v) for k, v in (inflation or {}).items()}}


def report(history, params, started, finished, transform_file=None, reference_file=None, saved=None,
           refusal=None):
    """The calibration report (a dict for YAML): the saved (or last) result, its uncertainty and how it was got.

    `history`: the Calibrator's CycleResults; `saved`: the CycleResult that was
    written (None when none was); `started`, `finished`: [s] wall or ROS time;
    `refusal`: why the run ended without saving (stopping_decision), when it
    is more than the last cycle's reason.
    """
    shown = saved or (history[-1] if history else None)
    out = _run(history, started, finished, saved, refusal, {'transform': transform_file, 'reference': reference_file},
               {'precision': params.mode, 'poses': int(params.poses),
                'left_to_base': [float(v) for v in params.left_to_base]})
    if shown is None or shown.covariance is None:
        return out
    x, y, yaw = geometry.matrix_to_se2(shown.right_to_left)
    out.update({
        'transform': {'frame': 'laser_right -> laser_left', 'x_m': float(x), 'y_m': float(y),
                      'yaw_rad': float(yaw), 'yaw_deg': float(math.degrees(yaw) % 360.0),
                      'matrix': [[float(v) for v in row] for row in shown.right_to_left]},
        'uncertainty': _uncertainty(shown.sigma, shown.covariance, shown.weak_direction,
                                    'x [m], y [m], yaw [rad] of laser_right in laser_left', params, shown.inflation),
        'residuals': {'point_to_line_rms_m': float(shown.residual_rms), 'pairs': int(shown.pairs),
                      'overlap_rms_m': float(shown.rms)},
        'overlap': {'points': int(shown.overlap_points), 'distance_m': float(params.overlap_distance)},
        'free_space_violations': {'share': float(shown.free_space_violations),
                                  'limit': float(params.max_free_space_violations)},
        'poses_used': {'count': int(shown.poses), 'scans_per_pose': [int(s) for s in shown.pose_scans]},
        'candidates_refined': int(shown.candidates),
    })
    return out


def _optional(value):
    return None if value is None else float(value)


def joint_report(history, params, gauge, started, finished, mountings_file=None, reference_file=None, saved=None,
                 refusal=None):
    """The joint calibration's report (a dict for YAML), the same kind as report() with one entry per scanner.

    `history`: the JointCalibrator's JointCycles; `gauge`: the scanner held at
    its measured mounting; the rest as report(). Per scanner: its mounting in
    base_footprint, its uncertainty and the figures the named checks judged
    (the gauge has none: it is as measured); then the loop closure and the
    poses.
    """
    shown = saved or (history[-1] if history else None)
    out = _run(history, started, finished, saved, refusal, {'mountings': mountings_file, 'reference': reference_file},
               {'precision': params.mode, 'poses': int(params.poses), 'gauge': gauge})
    if shown is None or not shown.mountings:
        return out
    scanners = []
    for name, (x, y, yaw) in shown.mountings.items():
        covariance = np.asarray(shown.covariances[name])
        entry = {'name': name, 'gauge': name == gauge, 'xyz_yaw': [float(x), float(y), float(yaw)],
                 'yaw_deg': math.degrees(yaw),
                 'uncertainty': _uncertainty(np.sqrt(np.maximum(np.diag(covariance), 0.0)), covariance,
                                             weakest_translation(covariance),
                                             'x [m], y [m], yaw [rad] of %s in base_footprint' % name, params,
                                             shown.inflation)}
        figures = shown.evidence.get(name)
        if figures is not None:
            entry['checks'] = {
                'dock_points': {'points': int(figures['dock_points']), 'need': int(params.min_dock_points)},
                'offset_from_measured': {'m': float(figures['offset_m']),
                                         'limit_m': float(params.max_translation_offset)},
                'free_space_violations': {'share': float(figures['free_space_share']),
                                          'limit': float(params.max_free_space_violations),
                                          'worst_pair': (list(figures['free_space_pair'])
                                                         if figures['free_space_share'] > 0.0 else None)},
                'overlap': {'points': int(figures['overlap_points']), 'need': int(params.min_overlap_points),
                            'rms_m': float(figures['overlap_rms_m']), 'max_rms_m': float(params.max_rms),
                            'distance_m': float(params.overlap_distance)},
                'change_since_last_cycle': {'xy_m': _optional(figures['change_xy_m']),
                                            'yaw_rad': _optional(figures['change_yaw_rad']),
                                            'limits': [float(params.max_cycle_change_xy),
                                                       float(params.max_cycle_change_yaw)]}}
        scanners.append(entry)
    out['scanners'] = scanners
    out['residuals'] = {'point_to_line_rms_m': float(shown.residual_rms), 'pairs': int(shown.pairs)}
    closure = {'measured': shown.loop_closure is not None, 'note': shown.loop_note}
    if shown.loop_closure is not None:
        closure.update(xyz_yaw=[float(v) for v in shown.loop_closure],
                       sigma_xy_yaw=[float(v) for v in shown.loop_sigma])
    out['loop_closure'] = closure
    out['poses_used'] = {'count': int(shown.poses), 'scans_per_pose': [int(s) for s in shown.pose_scans]}
    return out


def write_report(path, data):
    """Write a report dict (report(), joint_report()) to `path` as YAML, atomically; returns `data`."""
    def write(tmp):
        with open(tmp, 'w') as f:
            f.write('# laser_calibration report (laser_node): units in the keys; see README "Calibration report"\n')
            yaml.safe_dump(data, f, default_flow_style=None, sort_keys=False, width=120)
    files.atomic_write(path, write)
    return data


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
    for scanner in data.get('scanners', ()):
        u, checks = scanner['uncertainty'], scanner.get('checks')
        lines.append('%s: x %.4f m, y %.4f m, yaw %.3f deg; 2-sigma: x %.2f mm, y %.2f mm, yaw %.4f deg%s'
                     % (scanner['name'], scanner['xyz_yaw'][0], scanner['xyz_yaw'][1], scanner['yaw_deg'],
                        u['two_sigma']['x_mm'], u['two_sigma']['y_mm'], u['two_sigma']['yaw_deg'],
                        '' if checks is None else '; %.1f %% free-space violations, %d overlapping pairs' % (
                            100.0 * checks['free_space_violations']['share'], checks['overlap']['points'])))
    if 'loop_closure' in data:
        loop = data['loop_closure']
        lines.append('loop closure: %.2f mm / %.4f deg (1-sigma %.2f mm / %.4f deg); %d pose(s) %s; %d cycles in %.0f s'
                     % (math.hypot(*loop['xyz_yaw'][:2]) * 1e3, math.degrees(abs(loop['xyz_yaw'][2])),
                        loop['sigma_xy_yaw'][0] * 1e3, math.degrees(loop['sigma_xy_yaw'][1]),
                        data['poses_used']['count'], data['poses_used']['scans_per_pose'], data['cycles']['run'],
                        data['time']['duration_s'])
                     if loop['measured'] else '%s; %d cycles in %.0f s' % (loop['note'], data['cycles']['run'],
                                                                           data['time']['duration_s']))
    return '\n'.join(lines)
