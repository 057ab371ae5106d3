"""A run as JUnit XML, the report format CI systems read: a test suite per dataset, a test case
per check; a check that fails the run (at --fail-on) is a failure, a warning that does not is
kept in the case's output."""

from xml.etree import ElementTree as ET

from calibra.project.checks import Result
from calibra.project.run import failed


def junit_xml(report: dict) -> str:
    suites = ET.Element("testsuites", name=f"calibra run {report['project']}", id=report["run_id"])
    for d in report["datasets"]:
        results = [Result(**r) for r in d["results"]]
        failing = [r for r in results if failed(r, report["fail_on"])]
        suite = ET.SubElement(suites, "testsuite", name=d["name"], tests=str(len(results)),
                              failures=str(len(failing)), skipped=str(sum(r.status == "skipped" for r in results)))
        for r in results:
            case = ET.SubElement(suite, "testcase", classname=f"{report['project']}.{d['name']}", name=r.check)
            if r in failing:
                ET.SubElement(case, "failure", message=r.message, type=f"{r.kind}:{r.severity}").text = \
                    "\n".join(str(row) for row in r.sample)
            elif r.status == "skipped":
                ET.SubElement(case, "skipped", message=r.message)
            else:
                ET.SubElement(case, "system-out").text = f"{r.status} ({r.severity}): {r.message}"
    ET.indent(suites)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(suites, encoding="unicode") + "\n"
