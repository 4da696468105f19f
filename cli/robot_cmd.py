"""``objsearch sim-robot`` and ``objsearch serve-robot``: the search on a ROS 1 robot over rosbridge."""

from __future__ import annotations

import json
import sys
import time

import click

from .options import (_non_negative, _positive, check_url, fail, handle_errors, memory_notes, memory_opt, parse_xy,
                      priors_opt, profile_range,
                      refuse_outputs, seed_type)
from .search_cmd import _start, profile_from, settings_options

DETECTION_TYPES = ["std_msgs/String", "vision_msgs/Detection2DArray", "darknet_ros_msgs/BoundingBoxes"]
# ROS 2 spellings (darknet_ros has no ROS 2 line); a ROS 1 name given with --ros 2 means its ROS 2 twin
DETECTION_TYPES_2 = ["std_msgs/msg/String", "vision_msgs/msg/Detection2DArray"]


def topic_options(f):
    for o in reversed([
        click.option("--pose-topic", default="/amcl_pose", show_default=True),
        click.option("--move-base", default="/move_base", show_default=True, help="move_base action namespace."),
        click.option("--detections-topic", default="/objsearch/detections", show_default=True),
        click.option("--detection-type", type=click.Choice(DETECTION_TYPES + DETECTION_TYPES_2), default=None,
                     help="Type of the detections topic [default: std_msgs/String; with --ros 2: the topic's type "
                          "as rosapi reports it, else std_msgs/msg/String]."),
        click.option("--frame", default="map", show_default=True, help="frame_id of goals and poses."),
        click.option("--ros", "ros_version", type=click.Choice(["1", "2"]), default="1", show_default=True,
                     help="ROS 1 (move_base, rosbridge 1.x) or ROS 2 (nav2, rosbridge 2.x)."),
        click.option("--nav-action", default="/navigate_to_pose", show_default=True,
                     help="--ros 2: nav2's NavigateToPose action."),
    ]):
        f = o(f)
    return f


def _probability(ctx, param, value):
    if value is not None and not (0 <= value <= 1):  # NaN fails both comparisons
        raise click.BadParameter(f"must lie in [0, 1], got {value}")
    return value


def _look_s(ctx, param, value):
    value = _non_negative(ctx, param, value)
    if value > 3600:
        raise click.BadParameter(f"must be at most 3600 s (one look), got {value:g}")
    return value


def load_class_names(path) -> list[str]:
    """One class name per line, line i = class id i (as a detector's names file, e.g. coco.names)."""
    from objsearch.errors import InputError

    try:
        lines = open(path, encoding="utf-8").read().splitlines()
    except OSError as exc:
        raise InputError(f"{path}: cannot read the class names ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file of class names") from None
    names = [x.strip() for x in lines]
    while names and not names[-1]:
        names.pop()
    if not names:
        raise InputError(f"{path}: no class names (one per line, line 1 = id 0)")
    if any(not n for n in names):
        raise InputError(f"{path}: line {names.index('') + 1}: empty class name")
    return names


def _topics(kw, default_type="std_msgs/String"):
    """The topic names, and the ROS version (1 or 2). ``default_type`` stands for a --detection-type
    not given (None: serve-robot --ros 2 asks rosapi)."""
    from objsearch.rosmsg import TopicNames, ros1_type, ros2_type

    ros = int(kw.pop("ros_version"))
    dtype = kw.pop("detection_type")
    nav_action = kw.pop("nav_action")
    if dtype is None and ros == 1:
        dtype = "std_msgs/String"
    elif dtype is None:
        dtype = default_type
    elif ros == 1 and dtype in DETECTION_TYPES_2:
        raise click.BadParameter(f"{dtype} is a ROS 2 type: use {ros1_type(dtype)}, or --ros 2",
                                 param_hint="--detection-type")
    elif ros == 2 and dtype == "darknet_ros_msgs/BoundingBoxes":
        raise click.BadParameter("darknet_ros has no ROS 2 line: std_msgs/msg/String or vision_msgs/msg/Detection2DArray",
                                 param_hint="--detection-type")
    if ros == 2 and dtype is not None:
        dtype = ros2_type(dtype)
    fields = dict(pose=kw.pop("pose_topic"), move_base=kw.pop("move_base"), detections=kw.pop("detections_topic"),
                  detections_type=dtype, frame=kw.pop("frame"), nav_action=nav_action)
    if ros == 2:
        fields["camera_type"] = "sensor_msgs/msg/CompressedImage"
    return TopicNames(**fields), ros


@click.command("sim-robot")
@click.argument("world_yaml", type=click.Path(dir_okay=False))
@click.option("--placements", required=True, type=click.Path(dir_okay=False), help="Placements YAML (the hidden targets).")
@click.option("--index", type=click.IntRange(min=0), required=True, help="Which placement is hidden (counts from 0).")
@click.option("--host", default="127.0.0.1", show_default=True, help="Address to bind (loopback unless told otherwise).")
@click.option("--port", type=click.IntRange(0, 65535), default=9090, show_default=True)
@click.option("--time-scale", type=float, default=1.0, show_default=True, callback=_positive,
              help="Simulated clock runs K times faster than real time.")
@click.option("--start", default="home", show_default=True, callback=_start, help="home, entrance (of the target's room) or X,Y[,YAW].")
@click.option("--auth-secret", type=click.Path(dir_okay=False), default=None, help="Require rosauth with this shared secret.")
@click.option("--certfile", type=click.Path(dir_okay=False), default=None, help="TLS certificate: serve wss://.")
@click.option("--keyfile", type=click.Path(dir_okay=False), default=None)
@click.option("--p-detect", type=float, default=0.9, show_default=True, callback=profile_range("robot.p_detect"),
              help="Detection probability per frame when in view.")
@click.option("--p-false", type=float, default=0.0, show_default=True, callback=profile_range("robot.p_false"),
              help="False-positive probability per frame.")
@click.option("--fault", "faults", multiple=True,
              help="Test faults: drop-connection:N, abort:N, stop-pose:N, malformed:N, binary:N (N = goal number); "
                   "--ros 2 also: reject:N, volatile-pose, late-detector:SECONDS.")
@click.option("--goal-mode", type=click.Choice(["blocking", "threaded"]), default="blocking", show_default=True,
              help="--ros 2: rosbridge 2.1.0's send_action_goals_in_new_thread false (a goal holds its connection) or true.")
@click.option("--camera", is_flag=True, help="Publish plain JPEG frames on the camera topic (for model: detectors).")
@click.option("--camera-raw", is_flag=True, help="--ros 2: the frames as sensor_msgs/msg/Image (rgb8), not CompressedImage.")
@click.option("--log", "log_path", type=click.Path(dir_okay=False), default=None, help="JSON Lines log of what the robot received and did.")
@click.option("--seed", type=seed_type, default=0, show_default=True)
@topic_options
@handle_errors
def sim_robot(world_yaml, placements, index, host, port, time_scale, start, auth_secret, certfile, keyfile, p_detect, p_false,
              faults, goal_mode, camera, camera_raw, log_path, seed, **kw):
    """A simulated TurtleBot 2 behind a rosbridge (v2) websocket: amcl pose, move_base, a detector.
    With --ros 2: a nav2 robot behind rosbridge 2.x (NavigateToPose, /tf, ROS 2 types).

    Run it in one terminal and `objsearch serve-robot` in another.

    \b
    Example:
      objsearch sim-robot examples/small_house/world.yaml --placements examples/small_house/targets.yaml \\
        --index 0 --port 9090 --time-scale 20
    """
    import asyncio

    from objsearch.errors import InputError
    from objsearch.simrobot import Faults, SimRobot
    from objsearch.simulation import RobotModel, load_placements, start_pose
    from objsearch.world import load_world

    if keyfile and not certfile:
        raise click.BadParameter("--keyfile needs --certfile (wss:// serves both)", param_hint="--keyfile")
    inputs = [world_yaml, placements, auth_secret, certfile, keyfile]
    refuse_outputs([], inputs, replaced=[log_path])  # the log is appended to; never an input
    topics, ros = _topics(kw)
    if ros == 2 and auth_secret:
        raise click.UsageError("--auth-secret: rosbridge 2.x has no rosauth (--ros 2)")
    if camera_raw:
        if ros != 2:
            raise click.BadParameter("only with --ros 2", param_hint="--camera-raw")
        from dataclasses import replace

        topics, camera = replace(topics, camera_type="sensor_msgs/msg/Image"), True
    world = load_world(world_yaml)
    refuse_outputs([], inputs + [world.map.yaml_path, world.map.image_path], replaced=[log_path])
    pls = load_placements(placements)
    # checked against the files, so data errors (exit 1) as search's --index, not usage errors
    if index >= len(pls):
        raise InputError(f"{placements}: placements: {len(pls)} placement(s), so --index {index} is out of range "
                         f"(0..{len(pls) - 1})")
    pl = pls[index]
    if start == "entrance":
        room = world.room_at(pl.x, pl.y)
        pose = start_pose(world, "entrance", room.id if room else world.rooms[0].id)
    else:
        pose = start_pose(world, start, None)
    # where its drive model (objsearch/simrobot.py, the TurtleBot's radius) can stand, as search's --start
    from objsearch.simulation import check_start
    from objsearch.viewpoints import DEFAULT_ROBOT_RADIUS_M

    check_start(world, pose[0], pose[1], pose[2], robot_radius_m=DEFAULT_ROBOT_RADIUS_M, name="--start")
    f = Faults()
    for spec in faults:
        name, _, n = spec.partition(":")
        key = {"drop-connection": "drop_connection_at_goal", "abort": "abort_goal", "stop-pose": "stop_pose_after_goal",
               "malformed": "malformed_at_goal", "binary": "binary_at_goal", "reject": "reject_goal",
               "late-detector": "late_detector_s"}.get(name)
        if name == "volatile-pose" and not n and ros == 2:
            f.volatile_pose = True
            continue
        if name in ("reject", "late-detector") and ros != 2:
            key = None
        if key == "late_detector_s":
            try:
                f.late_detector_s = float(n)
            except ValueError:
                key = None
            if key and 0 <= f.late_detector_s < float("inf"):
                continue
            key = None
        if key is None or not n.isdigit():
            raise click.BadParameter(f"unknown fault {spec!r}", param_hint="--fault")
        setattr(f, key, int(n))
    secret = None
    if auth_secret:
        from objsearch.robot import Auth

        secret = Auth.from_file(auth_secret).secret
    ssl_ctx = None
    if certfile:
        import ssl

        ssl_ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
        ssl_ctx.load_cert_chain(certfile, keyfile)
    log = open(log_path, "a", encoding="utf-8") if log_path else None
    sim = SimRobot(world, pl, pose, robot=RobotModel(p_detect=p_detect, p_false=p_false), time_scale=time_scale,
                   topics=topics, auth_secret=secret, faults=f, seed=seed, log=log, camera=camera, ros=ros, goal_mode=goal_mode)

    def ready(server):
        port_ = next(iter(server.sockets)).getsockname()[1]
        scheme = "wss" if ssl_ctx else "ws"
        print(json.dumps({"event": "listening", "url": f"{scheme}://{host}:{port_}", "target": pl.target, "x": pl.x, "y": pl.y,
                          **({"ros": 2, "goal_mode": goal_mode} if ros == 2 else {})}), flush=True)

    try:
        asyncio.run(sim.serve(host, port, ready=ready, ssl_context=ssl_ctx))
    finally:
        if log:
            log.close()


@click.command("serve-robot")
@click.argument("world_yaml", type=click.Path(dir_okay=False))
@priors_opt
@click.option("--target", required=True, help="Target class, e.g. cup.")
@click.option("--bridge", default="ws://127.0.0.1:9090", show_default=True, help="rosbridge websocket URL (ws:// or wss://).")
@click.option("--detector", default=None, help="topic:/NAME (detections topic) or model:FILE (in-process detector on the camera).")
@click.option("--threshold", type=float, default=0.5, show_default=True, callback=_probability, help="Minimum detection score, in [0, 1].")
@click.option("--look-s", type=float, default=1.0, show_default=True, callback=_look_s, help="Seconds to collect detections at each look.")
@click.option("--class-names", "class_names_path", type=click.Path(dir_okay=False), default=None,
              help="Class names of vision_msgs ids, one per line (line 1 = id 0) [default: COCO's 80].")
@click.option("--state", "state_path", type=click.Path(dir_okay=False), default=None, help="Save (and resume from) the search state here.")
@click.option("--dry-run", is_flag=True, help="Plan and print the goals without moving the robot.")
@click.option("--from", "from_xy", default=None, callback=parse_xy, help="With --dry-run: plan from X,Y instead of the robot's pose.")
@click.option("--auth-secret", type=click.Path(dir_okay=False), default=None, help="rosauth: shared secret file for the MAC.")
@click.option("--pose-timeout-s", type=float, default=15.0, show_default=True, callback=_positive,
              help="No pose and no move_base status this long during a goal: cancel and stop.")
@click.option("--reconnect-timeout-s", type=float, default=30.0, show_default=True, callback=_positive)
@click.option("--max-reconnects", type=click.IntRange(min=0), default=5, show_default=True,
              help="Stop (exit 4) when the connection was lost more often than this.")
@click.option("--cafile", type=click.Path(), default=None, help="wss://: trust this CA certificate (PEM).")
@click.option("--insecure", is_flag=True, help="wss://: do not verify the server's certificate.")
@click.option("--base-frame", default=None,
              help="Robot frame looked up in /tf (map → it) [default: base_footprint, else base_link].")
@click.option("--answer-timeout-s", type=float, default=5.0, show_default=True, callback=_positive,
              help="--ros 2: a goal with neither feedback nor result this long is taken as rejected.")
@click.option("--camera-topic", default=None,
              help="With model:FILE, the camera topic [default: /camera/rgb/image_raw/compressed].")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None,
              help="A PNG redrawn after every look: the updated map, the path, the segment looked at (watch it live).")
@click.option("--seed", type=seed_type, default=0, show_default=True)
@memory_opt
@settings_options()
@topic_options
@handle_errors
def serve_robot(world_yaml, priors, target, bridge, detector, threshold, look_s, class_names_path, state_path, dry_run, from_xy,
                auth_secret, pose_timeout_s, reconnect_timeout_s, max_reconnects, cafile, insecure, base_frame,
                answer_timeout_s, camera_topic, plot_path, seed, memory_path, **kw):
    """Run the search on a ROS 1 robot through rosbridge, or with --ros 2 on a nav2 robot through
    rosbridge 2.x: one JSON line per event on stdout.

    Events: planned, goal_sent, reached, looked, detected, updated, room_covered, found, gave_up
    (and unreachable, connection_lost, reconnected, goal_resumed, malformed, bridge_status, warning,
    detection_topic, interrupted, robot_failure; with --ros 2 also feedback, goal_unanswered,
    detection_type). Exit codes: 0 found (also: --state holds a finished
    search), 3 not found after covering every room, 4 robot failure (connection, TLS, authentication,
    no pose, no move_base status, detection topic of the wrong type), 1 bad input, 2 usage,
    130 interrupted (state saved). docs/robot.md has the details. With --memory FILE the search
    starts from what the house's memory knows and appends its outcome when it ends (found or not;
    a search interrupted and resumed with --state is recorded once, when it ends: docs/memory.md).

    \b
    Example:
      objsearch serve-robot examples/small_house/world.yaml --target cup \\
        --bridge ws://turtlebot:9090 --state cup.state.json
      objsearch serve-robot examples/small_house/world.yaml --target cup --ros 2 \\
        --bridge ws://turtlebot4:9090 --detector topic:/objsearch/detections
    """
    import threading

    from objsearch.priors import load_priors
    from objsearch.robot import Auth, Exit, RobotError, make_robot, serve, strict_json, tls_options
    from objsearch.vocabulary import normalise
    from objsearch.world import load_world

    scheme, host, _ = check_url(bridge, ("ws", "wss"), "--bridge", default_port=9090)
    inputs = [world_yaml, priors, class_names_path, auth_secret, cafile, kw.get("profile")]
    # the state is read back and rewritten, the plot redrawn at every look: both may exist, neither
    # may be an input or the other one, and their folders must exist
    refuse_outputs([], inputs, replaced=[state_path, plot_path, memory_path])
    if cafile and insecure:
        raise click.BadParameter("--cafile and --insecure exclude each other", param_hint="--insecure")
    if (cafile or insecure) and scheme != "wss":
        raise click.BadParameter("only with a wss:// --bridge", param_hint="--cafile/--insecure")
    if cafile:  # a missing or unreadable certificate: one line, exit 1, before the world is loaded
        tls_options(host, cafile)
    class_names = load_class_names(class_names_path) if class_names_path else None
    topics, ros = _topics(kw, default_type=None)
    if ros == 2 and auth_secret:
        raise click.UsageError("--auth-secret: rosbridge 2.x has no rosauth, so --ros 2 takes none")
    if camera_topic:
        from dataclasses import replace as _replace

        topics = _replace(topics, camera=camera_topic)
    profile = profile_from(kw)
    profile.make_planner()  # the planner's settings checked before connecting
    config, timing = profile.config, profile.robot
    target = normalise(target)
    p = load_priors(priors)
    p.check_target(target)
    world = load_world(world_yaml)
    refuse_outputs([], inputs + [world.map.yaml_path, world.map.image_path], replaced=[state_path, plot_path])
    out = sys.stdout
    lock = threading.Lock()  # events come from the search and from roslibpy's thread

    def emit(kind, **fields):
        with lock:
            out.write(strict_json({"event": kind, "t": round(time.time(), 3), **fields}) + "\n")
            out.flush()

    detect_fn = None
    if detector and detector.startswith("topic:"):
        from dataclasses import replace

        topics = replace(topics, detections=detector[len("topic:"):])
    elif detector and detector.startswith("model:"):
        from objsearch.detector import load_detector

        refuse_outputs([], [detector[len("model:"):]], replaced=[state_path, plot_path])
        det = load_detector(detector[len("model:"):])

        def detect_fn(robot):
            time.sleep(min(look_s, 0.5))
            img = robot.latest_image()
            return [] if img is None else det.detect(img)
    elif detector:
        raise click.BadParameter(f"expected topic:/NAME or model:FILE, got {detector!r}", param_hint="--detector")

    if dry_run and from_xy is not None:
        return _dry_run(world, p, target, profile, from_xy, emit, seed)
    auth = Auth.from_file(auth_secret) if auth_secret else None
    if state_path and __import__("os").path.exists(state_path):
        from objsearch.robot import check_loop_state, load_state, state_identity
        from objsearch.search import SearchLoop

        doc = load_state(state_path, state_identity(world, target))  # refuse another search's state before connecting
        check_loop_state(doc["loop"], SearchLoop(world, p, target, config, profile.make_planner(), rng=seed,
                                                 robot=timing), state_path)
        if doc["loop"].get("found") is True:  # a finished search: say what it found, move nothing
            if memory_path is not None:  # and make sure the memory has it
                from objsearch.memory import house_key
                from objsearch.probmap import Adjustment
                from objsearch.robot import memory_state, remember_finished

                m = memory_state(doc, state_path)
                loop = SearchLoop(world, p, target, config, profile.make_planner(), rng=seed, robot=timing,
                                  adjust=Adjustment(**m["adjust"]) if m and m.get("adjust") else None)
                loop.restore(doc["loop"])
                remember_finished(memory_path, house_key(world_yaml), target, doc, loop)
            emit("found", resumed=True, looks=doc["loop"].get("looks"), **(doc.get("found_at") or {}))
            sys.exit(int(Exit.FOUND))

    def robot_failure(exc):
        emit("robot_failure", error=str(exc))
        fail(str(exc), int(Exit.ROBOT_FAILURE))

    try:
        robot = make_robot(bridge, topics, ros, auth=auth, pose_timeout_s=pose_timeout_s,
                           reconnect_timeout_s=reconnect_timeout_s, on_event=emit, class_names=class_names,
                           max_reconnects=max_reconnects, cafile=cafile, insecure=insecure, base_frame=base_frame,
                           answer_timeout_s=answer_timeout_s)
    except RobotError as exc:
        robot_failure(exc)
    try:
        if detect_fn is not None:
            robot.subscribe_camera()
        else:
            problem = robot.check_detection_topic()
            if problem:
                emit("detection_topic", error=problem)
                robot_failure(RobotError(problem))
        try:
            if dry_run:
                x, y, yaw = robot.pose()
                return _dry_run(world, p, target, profile, (x, y, yaw), emit, seed)
            memory_notes(memory_path)
            from objsearch.memory import house_key

            code = serve(world, p, target, config, robot, emit, state_path, look_s, threshold, detect_fn, seed,
                         on_update=_live_plot(world, target, config, plot_path) if plot_path else None, timing=timing,
                         planner=profile.make_planner(), memory_path=memory_path, house=house_key(world_yaml))
        except RobotError as exc:
            robot_failure(exc)
    finally:
        robot.close()
    sys.exit(int(code))


def _live_plot(world, target, config, path):
    """A callback that redraws the search so far (atomically replaced, so viewers reload a whole file)."""
    import numpy as np

    from objsearch.plotting import plot_probmap
    from objsearch.probmap import ProbMap

    def draw(loop, poses, v, seg, detected):
        values = np.zeros(world.map.data.shape)
        for room in loop.s.prob:
            values += loop.full_map(room)
        pm = ProbMap(values, world.map.info, target, None)
        ov = [{"path": [list(p) for p in poses]}, {"best": {"x": v.x, "y": v.y}, "best_segments": [{"yaw": seg.yaw}]}]
        plot_probmap(pm, world, path, overlays=ov, sensor=config.sensor, dpi=90,
                     title=f"look {loop.s.looks}, in the {str(loop.room).replace('_', ' ')}: "
                           f"{'the ' + target + ' seen' if detected else 'nothing seen'}; map: after the looks so far")

    return draw


class _DryBody:
    """A robot that stands at ``pose`` and only says which goals it would be sent."""

    def __init__(self, pose, emit):
        self._pose = (pose[0], pose[1], pose[2] if len(pose) > 2 else None)
        self._emit = emit
        self._seq = 0

    def pose(self):
        return self._pose

    def go_to(self, x, y, yaw):
        import math

        from objsearch.episode import NavResult

        self._emit("goal", dry_run=True, seq=self._seq, x=x, y=y, yaw=yaw, frame_id="map", qz=math.sin(yaw / 2),
                   qw=math.cos(yaw / 2))
        self._seq += 1
        return NavResult.SUCCEEDED

    def look(self):
        from objsearch.episode import Sighting

        return Sighting(False)

    def cancel(self):
        pass

    def clock(self):
        return 0.0


def _dry_run(world, priors, target, profile, xy, emit, seed):
    """The first step of the search from ``xy`` through the same driver as a real run
    (objsearch/episode.py): its plan and the goals it would send, nothing moved."""
    from objsearch import episode
    from objsearch.search import SearchLoop

    loop = SearchLoop(world, priors, target, profile.config, profile.make_planner(), rng=seed, robot=profile.robot)

    def shown(kind, **fields):
        if kind in ("planned", "gave_up"):
            emit(kind, **fields, **({"dry_run": True} if kind == "planned" else {}))

    episode.run(loop, _DryBody(xy, emit), shown, max_steps=1)
