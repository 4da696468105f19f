"""What rosapi's params.py calls of ros2cli's ros2param.api (see ../README.md): one parameter
service call of another node, answered or a RuntimeError (rosapi catches it)."""

import rclpy
from rcl_interfaces.srv import GetParameters, SetParameters


def _call(node, srv_type, service, request):
    client = node.create_client(srv_type, service)
    try:
        if not client.wait_for_service(timeout_sec=5.0):
            raise RuntimeError(f"no service {service} within 5 s")
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future)
        if future.result() is None:
            raise RuntimeError(f"{service}: {future.exception()}")
        return future.result()
    finally:
        node.destroy_client(client)


def call_get_parameters(*, node, node_name, parameter_names):
    return _call(node, GetParameters, f"{node_name}/get_parameters", GetParameters.Request(names=parameter_names))


def call_set_parameters(*, node, node_name, parameters):
    return _call(node, SetParameters, f"{node_name}/set_parameters", SetParameters.Request(parameters=parameters))
