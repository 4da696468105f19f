"""What rosapi's proxy.py calls of ros2cli's ros2service.api (see ../README.md)."""

from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden


def get_service_names_and_types(*, node, include_hidden_services=False):
    return [(n, t) for n, t in node.get_service_names_and_types()
            if include_hidden_services or not topic_or_service_is_hidden(n)]


def get_service_names(*, node, include_hidden_services=False):
    return [n for n, _ in get_service_names_and_types(node=node, include_hidden_services=include_hidden_services)]
