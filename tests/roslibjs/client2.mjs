// roslibjs 2.x (npm `roslib`) as an independent ROS 2 client of a rosbridge 2.x server: subscribes to
// /map and /amcl_pose, asks rosapi for a topic's type, drives nav2's NavigateToPose with
// ROSLIB.Action (rosbridge's send_action_goal), then sends a second goal and cancels it at its first
// feedback (cancel_action_goal on the same connection), and prints what it saw as one JSON line.
//
//   node tests/roslibjs/client2.mjs PACKAGE_DIR ws://127.0.0.1:PORT X Y X2 Y2
// PACKAGE_DIR: tests/roslibjs/v2, where `npm ci` installed roslib 2.x (1.x has no ROS 2 actions).
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { pathToFileURL } from 'node:url';

const [dir, url, gx, gy, cx, cy] = process.argv.slice(2);
const pkgDir = join(dir, 'node_modules', 'roslib');
const pkg = JSON.parse(readFileSync(join(pkgDir, 'package.json'), 'utf8'));
const ROSLIB = await import(pathToFileURL(join(pkgDir, pkg.exports['.'].import)).href);

const out = { version: pkg.version, poses: 0, feedback: 0 };
const fail = (why) => { console.error(`roslibjs client: ${why}`); process.exit(1); };
const timer = setTimeout(() => fail(`timed out: ${JSON.stringify(out)}`), 60000);

const ros = new ROSLIB.Ros({ url });
ros.on('error', (e) => fail(`connection error ${e && e.message ? e.message : e}`));
await new Promise((resolve) => ros.on('connection', resolve));

const map = new ROSLIB.Topic({ ros, name: '/map', messageType: 'nav_msgs/msg/OccupancyGrid' });
const gotMap = new Promise((resolve) => map.subscribe((m) => {
  out.map = { width: m.info.width, height: m.info.height, resolution: m.info.resolution, stamp: Object.keys(m.header.stamp).sort() };
  resolve();
}));
const pose = new ROSLIB.Topic({ ros, name: '/amcl_pose', messageType: 'geometry_msgs/msg/PoseWithCovarianceStamped' });
pose.subscribe((m) => { out.poses += 1; out.last = m.pose.pose.position; });
const service = new ROSLIB.Service({ ros, name: '/rosapi/topic_type', serviceType: 'rosapi_msgs/srv/TopicType' });
out.topic_type = await new Promise((resolve, reject) => service.callService({ topic: '/amcl_pose' }, (r) => resolve(r.type), reject));
await gotMap;

const nav = new ROSLIB.Action({ ros, name: '/navigate_to_pose', actionType: 'nav2_msgs/action/NavigateToPose' });
const goal = (x, y) => ({
  pose: { header: { frame_id: 'map', stamp: { sec: 0, nanosec: 0 } }, pose: { position: { x: Number(x), y: Number(y), z: 0 }, orientation: { x: 0, y: 0, z: 0, w: 1 } } },
  behavior_tree: '',
});
out.result = await new Promise((resolve) => {
  nav.sendGoal(goal(gx, gy), (values) => resolve({ ok: true, values }), (fb) => { out.feedback += 1; out.distance = fb.distance_remaining; },
    (err) => resolve({ ok: false, err: String(err) }));
});
await new Promise((resolve) => setTimeout(resolve, 300));
out.at_goal = out.last;

// a second goal, canceled at its first feedback
out.second = await new Promise((resolve) => {
  let id = null;
  let sent = false;
  id = nav.sendGoal(goal(cx, cy), (values) => resolve({ ok: true, values }), () => {
    if (!sent) { sent = true; nav.cancelGoal(id); }
  }, (err) => resolve({ ok: false, err: String(err) }));
});
clearTimeout(timer);
console.log(JSON.stringify(out));
ros.close();
process.exit(0);
