// roslibjs (the npm package `roslib`, 1.x or 2.x) as an independent client of a rosbridge server:
// subscribes to /map and twice to /amcl_pose, drives the move_base action, calls a rosapi service,
// unsubscribes one of the two pose subscriptions, and prints what it saw as one JSON line.
//
//   node tests/roslibjs/client.mjs PACKAGE_DIR ws://127.0.0.1:PORT X Y
// PACKAGE_DIR: tests/roslibjs/v1 or v2, where `npm ci` installed that line of roslib.
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { join } from 'node:path';
import { pathToFileURL } from 'node:url';

const [dir, url, gx, gy] = process.argv.slice(2);

async function loadRoslib(dir) {
  const pkgDir = join(dir, 'node_modules', 'roslib');
  const pkg = JSON.parse(readFileSync(join(pkgDir, 'package.json'), 'utf8'));
  if (pkg.type === 'module') { // 2.x: ESM only
    return [pkg.version, await import(pathToFileURL(join(pkgDir, pkg.exports['.'].import)).href)];
  }
  return [pkg.version, createRequire(join(dir, 'package.json'))('roslib')]; // 1.x: CommonJS
}

const [version, ROSLIB] = await loadRoslib(dir);
const out = { version, poses_a: 0, poses_b: 0, poses_a_at_unsubscribe: null, poses_b_at_unsubscribe: null };
const fail = (why) => { console.error(`roslibjs client: ${why}`); process.exit(1); };
const timer = setTimeout(() => fail(`timed out: ${JSON.stringify(out)}`), 60000);

const ros = new ROSLIB.Ros({ url });
ros.on('error', (e) => fail(`connection error ${e && e.message ? e.message : e}`));
await new Promise((resolve) => ros.on('connection', resolve));

const map = new ROSLIB.Topic({ ros, name: '/map', messageType: 'nav_msgs/OccupancyGrid' });
const gotMap = new Promise((resolve) => map.subscribe((m) => {
  out.map = { width: m.info.width, height: m.info.height, resolution: m.info.resolution, cells: m.data.length };
  resolve();
}));
const poseA = new ROSLIB.Topic({ ros, name: '/amcl_pose', messageType: 'geometry_msgs/PoseWithCovarianceStamped' });
const poseB = new ROSLIB.Topic({ ros, name: '/amcl_pose', messageType: 'geometry_msgs/PoseWithCovarianceStamped' });
poseA.subscribe(() => { out.poses_a += 1; });
poseB.subscribe((m) => { out.poses_b += 1; out.last = m.pose.pose.position; });

const service = new ROSLIB.Service({ ros, name: '/rosapi/topic_type', serviceType: 'rosapi/TopicType' });
out.topic_type = await new Promise((resolve, reject) => service.callService({ topic: '/amcl_pose' }, (r) => resolve(r.type), reject));
const missing = new ROSLIB.Service({ ros, name: '/no/such/service', serviceType: 'std_srvs/Trigger' });
out.missing_service = await new Promise((resolve) => missing.callService({}, () => resolve('answered'), (e) => resolve(String(e))));
await gotMap;

const client = new ROSLIB.ActionClient({ ros, serverName: '/move_base', actionName: 'move_base_msgs/MoveBaseAction' });
const goal = new ROSLIB.Goal({
  actionClient: client,
  goalMessage: { target_pose: { header: { frame_id: 'map' }, pose: { position: { x: Number(gx), y: Number(gy), z: 0 }, orientation: { x: 0, y: 0, z: 0, w: 1 } } } },
});
out.statuses = [];
goal.on('status', (s) => { if (out.statuses[out.statuses.length - 1] !== s.status) out.statuses.push(s.status); });
goal.on('feedback', () => {
  if (out.poses_a_at_unsubscribe === null && out.poses_a >= 2) { // a moving robot: poses flow; drop one subscription
    poseA.unsubscribe();
    out.poses_a_at_unsubscribe = out.poses_a;
    out.poses_b_at_unsubscribe = out.poses_b;
  }
});
const result = new Promise((resolve) => goal.on('result', resolve));
goal.send();
await result;
await new Promise((resolve) => setTimeout(resolve, 500));
out.final_status = goal.status ? goal.status.status : null;
clearTimeout(timer);
console.log(JSON.stringify(out));
ros.close();
process.exit(0);
