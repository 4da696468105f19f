"""What rosapi's proxy.py and params.py call of ros2cli's ros2node.api (see ../README.md)."""

from collections import namedtuple

from rclpy.node import HIDDEN_NODE_PREFIX
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

NodeName = namedtuple("NodeName", ("name", "namespace", "full_name"))
TopicInfo = namedtuple("TopicInfo", ("name", "types"))


def get_absolute_node_name(node_name):
    if not node_name:
        return None
    return node_name if node_name.startswith("/") else "/" + node_name


def _split(full_name):
    namespace, _, name = get_absolute_node_name(full_name).rpartition("/")
    return name, namespace or "/"


def get_node_names(*, node, include_hidden_nodes=False):
    out = []
    for name, namespace in node.get_node_names_and_namespaces():
        if not include_hidden_nodes and (not name or name.startswith(HIDDEN_NODE_PREFIX)):
            continue
        out.append(NodeName(name, namespace, namespace.rstrip("/") + "/" + name))
    return out


def _by_node(query, remote_node_name, include_hidden):
    name, namespace = _split(remote_node_name)
    return [TopicInfo(n, t) for n, t in query(name, namespace) if include_hidden or not topic_or_service_is_hidden(n)]


def get_publisher_info(*, node, remote_node_name, include_hidden=False):
    return _by_node(node.get_publisher_names_and_types_by_node, remote_node_name, include_hidden)


def get_subscriber_info(*, node, remote_node_name, include_hidden=False):
    return _by_node(node.get_subscriber_names_and_types_by_node, remote_node_name, include_hidden)


def get_service_server_info(*, node, remote_node_name, include_hidden=False):
    return _by_node(node.get_service_names_and_types_by_node, remote_node_name, include_hidden)
