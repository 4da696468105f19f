#!/usr/bin/env python3
"""rosbridge_server 0.11.17's websocket server, bound to 127.0.0.1 only.

The upstream script's --address never reaches ``listenWS()`` (it binds 0.0.0.0), so the tests
start the same server through this small launcher of their own: rosbridge's RosbridgeWebSocket
protocol and ClientManager, autobahn's factory, ``listenWS(..., interface="127.0.0.1")``.
Run with Debian's /usr/bin/python3 and the environment of tests/ros1/setup_ros1.sh's env.sh.

    rosbridge_loopback.py PORT [--authenticate]
"""

import sys

import rospy
from autobahn.twisted.websocket import WebSocketServerFactory, listenWS
from rosbridge_server import ClientManager
from rosbridge_server.autobahn_websocket import RosbridgeWebSocket
from twisted.internet import reactor


def main():
    port = int(sys.argv[1])
    rospy.init_node("rosbridge_websocket", disable_signals=True)
    # the parameter persists in the master between runs: set it every time
    authenticate = "--authenticate" in sys.argv
    rospy.set_param("~authenticate", authenticate)
    RosbridgeWebSocket.authenticate = authenticate
    RosbridgeWebSocket.client_manager = ClientManager()
    factory = WebSocketServerFactory(f"ws://127.0.0.1:{port}")
    factory.protocol = RosbridgeWebSocket
    factory.setProtocolOptions(allowNullOrigin=True)
    listenWS(factory, interface="127.0.0.1")
    rospy.loginfo("rosbridge websocket on ws://127.0.0.1:%d (authenticate=%s)", port, authenticate)
    print(f"rosbridge ready ws://127.0.0.1:{port}", flush=True)
    rospy.on_shutdown(lambda: reactor.callFromThread(reactor.stop))
    reactor.run(installSignalHandlers=True)
    rospy.signal_shutdown("reactor stopped")


if __name__ == "__main__":
    main()
