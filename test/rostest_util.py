"""Run a rostest suite from pytest and judge it by its result XML.

rostest's exit status and --text summary can say OK when a test node crashed
before writing results (Debian's hztest under a wrong PATH does). The XML
that rostest writes per suite records such a node as an error, so that is what
we assert on.
"""
import concurrent.futures
import json
import os
import queue
import subprocess
import threading
import time
import xml.etree.ElementTree as ET
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = PACKAGE_ROOT.parent / 'shared' / 'data' / 'real_scans'
REAL_BAG = SHARED_DATA / 'ccny_laser_scan_matcher_demo_urg04lx.bag'


def unit_cases(results_dir):
    """Names of the unittest cases the rostest node ran (rosunit's per-node XML)."""
    names = set()
    for xml in Path(results_dir).rglob('rosunit-*.xml'):
        names |= {c.get('name') for c in ET.parse(str(xml)).getroot().iter('testcase')}
    return names


def assert_cases_ran(results_dir, expected):
    """Each of `expected` is a unittest case the rostest node ran: a case renamed or skipped fails here."""
    names = unit_cases(results_dir)
    for case in expected:
        assert case in names, 'test case %s did not run: %s' % (case, sorted(names))


def ros_env(extra=None):
    """Environment for ROS tools: Debian's /usr/bin first, as rostest needs."""
    env = dict(os.environ)
    env['PATH'] = '/usr/bin:/bin:' + env.get('PATH', '')
    env.pop('PYTHONHOME', None)
    if extra:
        env.update(extra)
    return env


def run_rostest(launch_file, results_dir, args=(), timeout=300, min_cases=1):
    """Run `rostest <launch_file> args...`; return (testcases, log) after checking the XML.

    Reads every result file rostest left (its own summary and each test
    node's), and raises AssertionError with rostest's output when there are
    fewer than `min_cases` test cases in the test nodes' files, or any failure
    or error.
    """
    results_dir = Path(results_dir)
    results_dir.mkdir(parents=True, exist_ok=True)
    env = ros_env({'ROS_TEST_RESULTS_DIR': str(results_dir),
                   'ROS_HOME': str(results_dir / 'ros_home'),
                   'ROS_LOG_DIR': str(results_dir / 'log')})
    cmd = ['rostest', '--results-base-dir', str(results_dir), str(launch_file)] + list(args)
    proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          timeout=timeout, universal_newlines=True)
    log = proc.stdout
    xmls = sorted(results_dir.rglob('*.xml'))
    assert any(x.name.startswith('rostest-') for x in xmls), \
        'rostest wrote no result XML (exit %d):\n%s' % (proc.returncode, log[-6000:])
    cases = []
    node_cases = 0
    for xml in xmls:
        try:
            root = ET.parse(str(xml)).getroot()
        except ET.ParseError as e:
            # rosunit opens its file when the test node starts and writes it when the
            # node ends: an empty one is a node killed at its time-limit or crashed.
            raise AssertionError('%s is not a result file (%s): its test node was killed at its time-limit '
                                 'or died before writing it.\n--- rostest output ---\n%s\n%s' % (
                                     xml.name, e, log[-6000:], node_log_tails(results_dir))) from None
        for case in root.iter('testcase'):
            problems = [c for c in case if c.tag in ('failure', 'error')]
            cases.append((case.get('name'), problems))
            node_cases += not xml.name.startswith('rostest-')
    assert node_cases >= min_cases, 'the test nodes reported %d test cases, expected at least %d:\n%s' % (
        node_cases, min_cases, log[-6000:])
    bad = ['%s: %s' % (name, '; '.join((p.get('message') or '') + ' ' + (p.text or '') for p in problems))
           for name, problems in cases if problems]
    assert not bad, 'rostest failures:\n%s\n--- rostest output ---\n%s\n%s' % (
        '\n'.join(bad), log[-8000:], node_log_tails(results_dir))
    assert proc.returncode == 0, 'rostest exit %d:\n%s' % (proc.returncode, log[-6000:])
    return cases, log


def node_log_tails(results_dir, lines=15, max_files=12):
    """The last lines of every node's log under results_dir (output=\"log\" nodes write there), newest first.

    What the simulator or a pipeline node said before a check failed is what
    explains it; CI keeps nothing but this message.
    """
    logs = sorted(Path(results_dir).rglob('*.log'), key=lambda f: f.stat().st_mtime, reverse=True)
    out = []
    for f in logs[:max_files]:
        try:
            text = f.read_text(errors='replace').splitlines()[-lines:]
        except OSError:
            continue
        if text:
            out.append('--- %s (last %d lines) ---\n%s' % (f.name, len(text), '\n'.join(text)))
    return '\n'.join(out)


def run_captured(cmd, timeout=60):
    """(exit status, stdout and stderr together) of a command, as a person at a terminal sees it."""
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True,
                          timeout=timeout)
    return proc.returncode, proc.stdout


def start_all_captured(cmds, timeout=60):
    """Futures of run_captured(cmd) for cmds, run in the background one command per core at a time.

    For commands that end by themselves and time nothing (a node refusing its parameters): they may
    run beside checks whose waits are generous, never beside one that measures a duration or a rate.
    """
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=len(os.sched_getaffinity(0)))
    futures = [pool.submit(run_captured, cmd, timeout) for cmd in cmds]
    pool.shutdown(wait=False)   # the queued commands still run; the threads end with the last one
    return futures


# Runs in the ROS interpreter: each line read is a JSON string of Python code, run as `python3 -c`
# would (fresh globals, sys.argv ['-c']); its last printed line is answered after REPLY.
_SNIPPET_RUNNER = r'''
import contextlib, io, json, sys, traceback
for line in sys.stdin:
    sys.argv = ['-c']
    printed = io.StringIO()
    try:
        with contextlib.redirect_stdout(printed):
            exec(compile(json.loads(line), '<snippet>', 'exec'), {'__name__': '__main__'})
        lines = printed.getvalue().strip().splitlines()
        reply = {'value': lines[-1] if lines else None}
    except BaseException:
        reply = {'error': printed.getvalue() + traceback.format_exc()}
    sys.stdout.write('%s%s\n' % (REPLY, json.dumps(reply)))
    sys.stdout.flush()
'''
_REPLY = '@@snippet-reply@@ '


class RosPython:
    """One ROS Python interpreter (/usr/bin/python3, ros_env) that runs code snippets one after the other.

    For many short, independent checks (roslaunch's loader and check): each snippet runs as a
    `python3 -c` of its own would see it (fresh globals, sys.argv ['-c']), without the second of
    interpreter start and ROS imports each.
    """

    def __init__(self, env):
        self.proc = subprocess.Popen(['/usr/bin/python3', '-u', '-c', 'REPLY = %r\n%s' % (_REPLY, _SNIPPET_RUNNER)],
                                     env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, universal_newlines=True, bufsize=1)
        self.lines = queue.Queue()   # what the interpreter printed, line by line; None once it exited
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.put(line)
        self.lines.put(None)

    def run(self, code, timeout=60.0):
        """The last line `code` printed, or AssertionError with its traceback and all the interpreter said."""
        assert self.proc.poll() is None, 'the ROS Python interpreter exited (%d)' % self.proc.returncode
        self.proc.stdin.write(json.dumps(code) + '\n')
        self.proc.stdin.flush()
        said = []
        deadline = time.monotonic() + timeout
        while True:
            try:
                line = self.lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise AssertionError('no answer in %g s to:\n%s\n%s' % (timeout, code, ''.join(said))) from None
            assert line is not None, 'the ROS Python interpreter exited (%s):\n%s' % (self.proc.poll(), ''.join(said))
            if line.startswith(_REPLY):
                reply = json.loads(line[len(_REPLY):])
                assert 'error' not in reply, '%s%s' % (''.join(said), reply['error'])
                return reply['value']
            said.append(line)

    def close(self):
        self.proc.stdin.close()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
